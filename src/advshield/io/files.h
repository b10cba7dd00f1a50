// Atomic file output: results are written to a temporary beside the target and renamed
// into place, so a killed run never leaves a half-written file.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace advshield {

/// Writes `content` to `path` atomically (temporary + fsync + rename). Throws InputError
/// naming the path if it cannot be written. In an MPI job only rank 0 writes; on the other
/// ranks this and CommitTemp do nothing (CommitTemp deletes the temporary).
void WriteFileAtomic(const std::string& path, const std::string& content);

/// The temporary path used while writing `path` (same directory, unique per process).
std::string TempPathFor(const std::string& path);

/// Renames `temp` over `path` (atomic on POSIX); throws InputError on failure.
void CommitTemp(const std::string& temp, const std::string& path);

/// Creates directory `dir` (and parents) if needed and checks that it is writable, before a
/// long run starts. Throws InputError naming the directory.
void EnsureWritableDirectory(const std::string& dir);

/// Reads a whole file; throws InputError naming the path if it cannot be read.
std::string ReadFile(const std::string& path);

/// 64-bit FNV-1a hash of `bytes` (change detection of stage inputs, not security).
uint64_t HashBytes(std::string_view bytes, uint64_t seed = 0xcbf29ce484222325ULL);
/// HashBytes of a file's content as 16 hex digits; throws InputError naming an unreadable path.
std::string HashFileHex(const std::string& path);
/// 16 hex digits of a 64-bit value.
std::string HexDigest(uint64_t value);

}  // namespace advshield
