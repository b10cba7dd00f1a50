cmake_minimum_required(VERSION 3.22)
# C is enabled because FindHDF5 compiles a C test program.
project(advshield VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ADVSHIELD_WITH_TORCH "Build the libtorch learning stack (learn/, train commands)" ON)
option(ADVSHIELD_WERROR "Treat compiler warnings as errors" OFF)
option(ADVSHIELD_NATIVE "Compile for the host CPU (-march=native)" ON)
option(ADVSHIELD_SANITIZE "Build with AddressSanitizer and UBSan (needs ADVSHIELD_WITH_TORCH=OFF)" OFF)
option(ADVSHIELD_TSAN "Build with ThreadSanitizer (needs ADVSHIELD_WITH_TORCH=OFF; plain threads replace TBB)" OFF)
option(ADVSHIELD_BENCH "Build the Google Benchmark programs in bench/" ON)
option(ADVSHIELD_FUZZ "Build the libFuzzer targets of fuzz/ (needs clang; scripts/fuzz.sh)" OFF)
option(ADVSHIELD_PYTHON "Build the Python module (pybind11; docs/python.md)" ON)
option(ADVSHIELD_MPI "Spread runs over the ranks of an MPI job when MPI is found (docs/cluster.md)" ON)
if(ADVSHIELD_SANITIZE OR ADVSHIELD_TSAN OR ADVSHIELD_FUZZ)
  set(ADVSHIELD_PYTHON OFF)  # an instrumented module would need the sanitizer runtime preloaded into python
  set(ADVSHIELD_MPI OFF)     # Debian's OpenMPI is not sanitizer-built; the release build tests MPI
endif()
if(ADVSHIELD_PYTHON)
  # The static libraries are linked into the module, a shared object.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

add_compile_options(-Wall -Wextra)
if(ADVSHIELD_WERROR)
  add_compile_options(-Werror)
endif()
if(ADVSHIELD_NATIVE)
  # With AVX-512 the BO engine's whole runs are about 25% faster (docs/benchmarks.md). Every
  # build type compiles the same SIMD path, so the sanitizer builds check the code Release runs.
  # GCC 12's own AVX-512 intrinsic headers raise false uninitialized-value warnings when Eigen
  # inlines them (GCC PR 105593): -Wmaybe-uninitialized in Release and -Wuninitialized at -O2
  # with sanitizers. For GCC < 13 the first is off everywhere and the second in the non-Release
  # builds; Release keeps -Wuninitialized, so a definite uninitialised use still fails there.
  add_compile_options(-march=native)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    add_compile_options(-Wno-maybe-uninitialized)
    if(ADVSHIELD_SANITIZE OR ADVSHIELD_TSAN OR NOT CMAKE_BUILD_TYPE STREQUAL "Release")
      add_compile_options(-Wno-uninitialized)
    endif()
  endif()
endif()
if(ADVSHIELD_SANITIZE)
  if(ADVSHIELD_WITH_TORCH)
    message(FATAL_ERROR "ADVSHIELD_SANITIZE=ON needs -DADVSHIELD_WITH_TORCH=OFF (libtorch is not sanitizer-built)")
  endif()
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ADVSHIELD_TSAN)
  if(ADVSHIELD_WITH_TORCH OR ADVSHIELD_SANITIZE)
    message(FATAL_ERROR "ADVSHIELD_TSAN=ON needs -DADVSHIELD_WITH_TORCH=OFF and ADVSHIELD_SANITIZE=OFF")
  endif()
  # Debian's oneTBB is not built with ThreadSanitizer, which then cannot see the ordering its
  # scheduler provides: ParallelFor runs on plain std::threads in this build (core/parallel.cc).
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
  add_compile_definitions(ADVSHIELD_PLAIN_THREADS)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(NLopt REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(mujoco REQUIRED)
find_package(Boost REQUIRED)
find_package(Threads REQUIRED)
find_package(GTest REQUIRED)
# GLPK (Debian libglpk-dev): the exact recoverability LPs and the linear MPC fallback.
find_path(GLPK_INCLUDE_DIR glpk.h)
find_library(GLPK_LIBRARY glpk)
if(NOT GLPK_INCLUDE_DIR OR NOT GLPK_LIBRARY)
  message(FATAL_ERROR "GLPK not found (glpk.h, libglpk): install the Debian package libglpk-dev "
                      "(scripts/setup.sh does), or point CMake at it with -DGLPK_INCLUDE_DIR=... -DGLPK_LIBRARY=...")
endif()
if(ADVSHIELD_WITH_TORCH)
  find_package(Torch REQUIRED)
endif()

# Where the shipped data (MJCF models, tables) lives; found at run time relative to the
# executable or through this compiled-in source path, never through environment variables.
set(ADVSHIELD_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")

# ---- the library: one static library per module (docs/architecture.md "Module graph") ----
# Every module links only the modules it declares below (DEPS, lowest layers first), and the
# declared graph is the one place the layering is written: configure writes it, with each
# module's sources, headers and archive, to advshield-modules.json in the build tree, and the
# tests Layers.* (scripts/check_layers.py) fail on an include or a linked symbol that reaches a
# module not declared below it, or on a cycle. A new edge is a decision: add it here.
# libtorch is confined to the module `learn` (target advshield_learn); the trainers' options
# and hyper-parameter schema (`learn_options`) and the pipeline are in the core, which reaches
# the trainers only through PipelineLearners (pipeline/torch_learners.cc, compiled into
# `learn`), so builds without libtorch (the sanitizer and fuzz builds among them) load configs
# and run forest/LQR pipelines.
add_library(advshield_base INTERFACE)
target_include_directories(advshield_base INTERFACE src)
target_compile_definitions(advshield_base INTERFACE ADVSHIELD_DATA_DIR="${ADVSHIELD_DATA_DIR}"
                                                    ADVSHIELD_VERSION="${PROJECT_VERSION}")
target_link_libraries(advshield_base INTERFACE Eigen3::Eigen TBB::tbb NLopt::nlopt ${HDF5_C_LIBRARIES}
                      yaml-cpp nlohmann_json::nlohmann_json fmt::fmt mujoco::mujoco Boost::boost
                      Threads::Threads ${GLPK_LIBRARY})
target_include_directories(advshield_base SYSTEM INTERFACE ${HDF5_C_INCLUDE_DIRS} ${GLPK_INCLUDE_DIR})

set(ADVSHIELD_SRC ${CMAKE_CURRENT_SOURCE_DIR}/src/advshield)
set(ADVSHIELD_MODULE_JSON "")
set(ADVSHIELD_CORE_MODULES "")
# advshield_module(NAME [TORCH] [UNBUILT] [DIR d] [SOURCES ...] [HEADERS ...] [EXCLUDE ...] [DEPS ...]):
# the static library advshield_NAME from src/advshield/<DIR or NAME>/ (recursively) plus
# SOURCES and HEADERS (paths under src/advshield), minus EXCLUDE. UNBUILT declares the module
# (its files are still include-checked) without building it: `learn` in a build without libtorch.
function(advshield_module name)
  cmake_parse_arguments(M "TORCH;UNBUILT" "DIR" "SOURCES;HEADERS;EXCLUDE;DEPS" ${ARGN})
  set(sources "")
  set(headers "")
  if(NOT M_DIR AND NOT M_SOURCES)
    set(M_DIR ${name})
  endif()
  if(M_DIR)
    file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${ADVSHIELD_SRC}/${M_DIR}/*.cc)
    file(GLOB_RECURSE headers CONFIGURE_DEPENDS ${ADVSHIELD_SRC}/${M_DIR}/*.h)
  endif()
  foreach(f ${M_SOURCES})
    list(APPEND sources ${ADVSHIELD_SRC}/${f})
  endforeach()
  foreach(f ${M_HEADERS})
    list(APPEND headers ${ADVSHIELD_SRC}/${f})
  endforeach()
  foreach(f ${M_EXCLUDE})
    list(REMOVE_ITEM sources ${ADVSHIELD_SRC}/${f})
    list(REMOVE_ITEM headers ${ADVSHIELD_SRC}/${f})
  endforeach()
  set(archive "")
  if(NOT M_UNBUILT)
    add_library(advshield_${name} STATIC ${sources})
    target_link_libraries(advshield_${name} PUBLIC advshield_base)
    foreach(dep ${M_DEPS})
      target_link_libraries(advshield_${name} PUBLIC advshield_${dep})
    endforeach()
    set(archive "$<TARGET_FILE:advshield_${name}>")
  endif()
  set(files "")
  foreach(f ${sources} ${headers})
    file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${f})
    list(APPEND files "\"${rel}\"")
  endforeach()
  set(deps "")
  foreach(dep ${M_DEPS})
    list(APPEND deps "\"${dep}\"")
  endforeach()
  list(JOIN files ", " files)
  list(JOIN deps ", " deps)
  set(ADVSHIELD_MODULE_JSON "${ADVSHIELD_MODULE_JSON}  \"${name}\": {\"deps\": [${deps}], \"archive\": \"${archive}\", \"files\": [${files}]},\n" PARENT_SCOPE)
  if(NOT M_TORCH AND NOT M_UNBUILT)
    set(ADVSHIELD_CORE_MODULES ${ADVSHIELD_CORE_MODULES} advshield_${name} PARENT_SCOPE)
  endif()
endfunction()

advshield_module(core)
advshield_module(io DEPS core)
advshield_module(spec DEPS core)
advshield_module(bo DEPS core)
advshield_module(forest DEPS io)
advshield_module(report DEPS io)
advshield_module(envs DEPS io spec)
advshield_module(policy DEPS envs)
advshield_module(rollout DEPS policy)
advshield_module(attack DEPS bo forest rollout)
advshield_module(shield DEPS attack)
advshield_module(eval DEPS shield)
advshield_module(ceiling DEPS eval)
advshield_module(fallback DEPS ceiling)
# The trainers' interface (options, schema, the functions PipelineLearners points at).
advshield_module(learn_options SOURCES learn/hyper.cc HEADERS learn/train.h learn/imitation.h learn/detector_train.h
                 DEPS shield)
advshield_module(pipeline EXCLUDE pipeline/torch_learners.cc pipeline/torch_learners.h DEPS fallback learn_options report)
# MPI (Debian libopenmpi-dev): on when found; only core/cluster.cc sees it.
if(ADVSHIELD_MPI)
  find_package(MPI COMPONENTS C)
  if(MPI_C_FOUND)
    target_link_libraries(advshield_core PRIVATE MPI::MPI_C)
    target_compile_definitions(advshield_core PRIVATE ADVSHIELD_HAVE_MPI=1)
    find_program(ADVSHIELD_MPIEXEC NAMES mpirun mpiexec)
  else()
    message(STATUS "MPI not found: advshield runs on one machine only (install libopenmpi-dev for MPI)")
  endif()
endif()
# `advshield`: the whole core library, what the CLI, tests, benchmarks and the module link.
add_library(advshield INTERFACE)
target_link_libraries(advshield INTERFACE ${ADVSHIELD_CORE_MODULES})

# ---- learning module (libtorch) -----------------------------------------------------------
set(ADVSHIELD_LEARN_MODULE DIR learn SOURCES pipeline/torch_learners.cc HEADERS pipeline/torch_learners.h
    EXCLUDE learn/hyper.cc learn/train.h learn/imitation.h learn/detector_train.h DEPS pipeline)
if(ADVSHIELD_WITH_TORCH)
  advshield_module(learn TORCH ${ADVSHIELD_LEARN_MODULE})
  target_link_libraries(advshield_learn PUBLIC ${TORCH_LIBRARIES})
  target_compile_definitions(advshield_learn PUBLIC ADVSHIELD_HAVE_TORCH=1)
else()
  advshield_module(learn UNBUILT ${ADVSHIELD_LEARN_MODULE})
endif()
string(REGEX REPLACE ",\n$" "\n" ADVSHIELD_MODULE_JSON "${ADVSHIELD_MODULE_JSON}")
file(GENERATE OUTPUT ${CMAKE_BINARY_DIR}/advshield-modules.json CONTENT "{\n${ADVSHIELD_MODULE_JSON}}\n")

# ---- command-line program ------------------------------------------------------------------
file(GLOB ADVSHIELD_APP_SOURCES CONFIGURE_DEPENDS apps/advshield/*.cc)
if(ADVSHIELD_WITH_TORCH AND TARGET advshield_learn)
  file(GLOB ADVSHIELD_APP_TORCH_SOURCES CONFIGURE_DEPENDS apps/advshield/torch/*.cc)
  list(APPEND ADVSHIELD_APP_SOURCES ${ADVSHIELD_APP_TORCH_SOURCES})
endif()
add_executable(advshield_cli ${ADVSHIELD_APP_SOURCES})
set_target_properties(advshield_cli PROPERTIES OUTPUT_NAME advshield RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_include_directories(advshield_cli PRIVATE apps)
target_link_libraries(advshield_cli PRIVATE advshield CLI11::CLI11)
if(TARGET advshield_learn)
  target_link_libraries(advshield_cli PRIVATE advshield_learn)
endif()
# tcmalloc as the program's allocator (not under the sanitizers, which bring their own; not in
# the Python module, whose allocator is the interpreter's): libtorch allocates and frees many
# small tensors per gradient step, and glibc's malloc spends a tenth of a SAC step on them.
option(ADVSHIELD_TCMALLOC "Link the advshield program with tcmalloc (gperftools)" ON)
if(ADVSHIELD_TCMALLOC AND NOT (ADVSHIELD_SANITIZE OR ADVSHIELD_TSAN OR ADVSHIELD_FUZZ))
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(TCMALLOC IMPORTED_TARGET libtcmalloc_minimal)
  if(NOT TCMALLOC_FOUND)
    message(FATAL_ERROR "tcmalloc not found: install libgoogle-perftools-dev (scripts/setup.sh) or configure with "
                        "-DADVSHIELD_TCMALLOC=OFF")
  endif()
  target_link_libraries(advshield_cli PRIVATE PkgConfig::TCMALLOC)
endif()

# ---- Python module ---------------------------------------------------------------------------
if(ADVSHIELD_PYTHON)
  # Debian's interpreter, which has Debian's pybind11, numpy, h5py and pytest, even when another
  # python3 comes first on PATH (pass -DPython3_EXECUTABLE=... to build for another one).
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  set(ADVSHIELD_PYTHON_SOURCES python/advshield_module.cc)
  if(TARGET advshield_learn)
    list(APPEND ADVSHIELD_PYTHON_SOURCES apps/advshield/torch/register_torch_loaders.cc)
  endif()
  pybind11_add_module(advshield_python MODULE ${ADVSHIELD_PYTHON_SOURCES})
  set_target_properties(advshield_python PROPERTIES OUTPUT_NAME advshield
                                                    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
  if(TARGET advshield_learn)
    target_link_libraries(advshield_python PRIVATE advshield_learn)
  else()
    target_link_libraries(advshield_python PRIVATE advshield)
  endif()
  install(TARGETS advshield_python LIBRARY DESTINATION ${Python3_SITEARCH})
  # The type stubs beside the module, in the build tree and installed.
  configure_file(python/advshield.pyi ${CMAKE_BINARY_DIR}/python/advshield.pyi COPYONLY)
  install(FILES python/advshield.pyi DESTINATION ${Python3_SITEARCH})
endif()

# ---- tests ---------------------------------------------------------------------------------
enable_testing()
include(GoogleTest)
file(GLOB_RECURSE ADVSHIELD_TEST_SOURCES CONFIGURE_DEPENDS tests/*_test.cc)
list(FILTER ADVSHIELD_TEST_SOURCES EXCLUDE REGEX ".*/tests/(learn|pipeline)/.*")
add_executable(advshield_tests ${ADVSHIELD_TEST_SOURCES})
target_link_libraries(advshield_tests PRIVATE advshield GTest::gtest GTest::gtest_main)
target_compile_definitions(advshield_tests PRIVATE
  ADVSHIELD_CLI_PATH="$<TARGET_FILE:advshield_cli>"
  ADVSHIELD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
add_dependencies(advshield_tests advshield_cli)
# Every test writes its temporaries under this build tree, not /tmp: two test runs on one
# machine (two checkouts, CI beside a developer) never share a scratch directory.
set(ADVSHIELD_TEST_TMP ${CMAKE_BINARY_DIR}/test-tmp)
file(MAKE_DIRECTORY ${ADVSHIELD_TEST_TMP})
set(ADVSHIELD_TEST_ENV "TMPDIR=${ADVSHIELD_TEST_TMP}" "TEST_TMPDIR=${ADVSHIELD_TEST_TMP}/")
gtest_discover_tests(advshield_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS core
                     ENVIRONMENT "${ADVSHIELD_TEST_ENV}")
# The library's layering (docs/architecture.md "Module graph"), as declared by advshield_module
# above: no module includes a header of, or links a symbol of, a module not below it.
add_test(NAME Layers.NoModuleIncludesAModuleAboveIt
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_layers.py includes ${CMAKE_CURRENT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR}/advshield-modules.json)
add_test(NAME Layers.NoModuleLinksASymbolOfAModuleAboveIt
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_layers.py symbols
                 ${CMAKE_BINARY_DIR}/advshield-modules.json)
set_tests_properties(Layers.NoModuleIncludesAModuleAboveIt Layers.NoModuleLinksASymbolOfAModuleAboveIt
                     PROPERTIES LABELS core ENVIRONMENT "${ADVSHIELD_TEST_ENV}")

if(TARGET advshield_learn)
  file(GLOB_RECURSE ADVSHIELD_LEARN_TEST_SOURCES CONFIGURE_DEPENDS tests/learn/*_test.cc tests/pipeline/*_test.cc)
  if(ADVSHIELD_LEARN_TEST_SOURCES)
    add_executable(advshield_learn_tests ${ADVSHIELD_LEARN_TEST_SOURCES})
    target_link_libraries(advshield_learn_tests PRIVATE advshield_learn GTest::gtest GTest::gtest_main)
    target_compile_definitions(advshield_learn_tests PRIVATE
      ADVSHIELD_CLI_PATH="$<TARGET_FILE:advshield_cli>"
      ADVSHIELD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    add_dependencies(advshield_learn_tests advshield_cli)
    gtest_discover_tests(advshield_learn_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 900 LABELS torch
                         ENVIRONMENT "${ADVSHIELD_TEST_ENV}")
    # The kill harness (docs/reliability.md), short: 8 SIGKILLs of a quick pipeline and of a
    # training run; scripts/kill_test.py --kills 50 is the long version.
    add_test(NAME KillHarness.QuickPipelineAndTrainingSurviveRandomKills
             COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/kill_test.py --bin $<TARGET_FILE:advshield_cli>
                     --config ${CMAKE_CURRENT_SOURCE_DIR}/configs/pendulum-weak-lqr-quick.yaml --kills 8 --train)
    set_tests_properties(KillHarness.QuickPipelineAndTrainingSurviveRandomKills PROPERTIES LABELS "torch;slow" TIMEOUT 600
                         ENVIRONMENT "${ADVSHIELD_TEST_ENV}")
    if(ADVSHIELD_MPIEXEC)
      # Single process against 2 and 3 ranks, and a killed rank (docs/cluster.md); Debian's
      # interpreter, which has h5py.
      set(ADVSHIELD_TEST_PYTHON /usr/bin/python3)
      if(Python3_EXECUTABLE)
        set(ADVSHIELD_TEST_PYTHON ${Python3_EXECUTABLE})
      endif()
      add_test(NAME Mpi.RanksWriteTheSingleProcessFiles
               COMMAND ${ADVSHIELD_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/mpi_test.py
                       --bin $<TARGET_FILE:advshield_cli> --mpirun ${ADVSHIELD_MPIEXEC} --kill
                       --config ${CMAKE_CURRENT_SOURCE_DIR}/configs/pendulum-weak-lqr-quick.yaml)
      set_tests_properties(Mpi.RanksWriteTheSingleProcessFiles PROPERTIES LABELS "torch;mpi;slow" TIMEOUT 900
                           ENVIRONMENT "${ADVSHIELD_TEST_ENV}")
    endif()
    if(TARGET advshield_python)
      # The Python module against the command line (tests/python/test_module.py).
      add_test(NAME Python.ModuleMatchesTheCommandLine
               COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests/python)
      set_tests_properties(Python.ModuleMatchesTheCommandLine PROPERTIES LABELS "torch;python" TIMEOUT 600
                           ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;ADVSHIELD_CLI=$<TARGET_FILE:advshield_cli>;ADVSHIELD_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR};${ADVSHIELD_TEST_ENV}")
      add_dependencies(advshield_learn_tests advshield_python)
    endif()
  endif()
endif()

# ---- benchmarks ----------------------------------------------------------------------------
if(ADVSHIELD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB ADVSHIELD_BENCH_SOURCES CONFIGURE_DEPENDS bench/*_bench.cc)
  foreach(src ${ADVSHIELD_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE advshield benchmark::benchmark)
    target_compile_definitions(${name} PRIVATE ADVSHIELD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  endforeach()
  file(GLOB ADVSHIELD_BENCH_TORCH_SOURCES CONFIGURE_DEPENDS bench/torch/*_bench.cc)
  if(TARGET advshield_learn)
    foreach(src ${ADVSHIELD_BENCH_TORCH_SOURCES})
      get_filename_component(name ${src} NAME_WE)
      add_executable(${name} ${src})
      target_link_libraries(${name} PRIVATE advshield_learn benchmark::benchmark)
      set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
    endforeach()
  endif()
endif()

# ---- fuzz targets (scripts/fuzz.sh; docs/reliability.md) -----------------------------------
if(ADVSHIELD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ADVSHIELD_FUZZ=ON needs clang (-DCMAKE_CXX_COMPILER=clang++-14), for libFuzzer")
  endif()
  # Each target compiles the few library sources it reaches, instrumented for libFuzzer.
  set(ADVSHIELD_FUZZ_SOURCES src/advshield/spec/spec.cc src/advshield/core/parse.cc src/advshield/core/types.cc)
  foreach(target spec values)
    add_executable(${target}_fuzz fuzz/${target}_fuzz.cc ${ADVSHIELD_FUZZ_SOURCES})
    target_include_directories(${target}_fuzz PRIVATE src)
    target_link_libraries(${target}_fuzz PRIVATE Eigen3::Eigen fmt::fmt)
    target_compile_options(${target}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
    target_link_options(${target}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
  # The file readers' and system files' targets reach much of the library: they link the whole
  # (instrumented) one.
  foreach(module ${ADVSHIELD_CORE_MODULES})
    target_compile_options(${module} PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  endforeach()
  foreach(target readers system robot config metrics)
    add_executable(${target}_fuzz fuzz/${target}_fuzz.cc)
    target_compile_definitions(${target}_fuzz PRIVATE ADVSHIELD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    target_link_libraries(${target}_fuzz PRIVATE advshield)
    target_compile_options(${target}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
    target_link_options(${target}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()
