#!/usr/bin/env python3
"""Checks the library's layering (docs/architecture.md "Module graph").

The graph is declared once, in CMakeLists.txt (`advshield_module(NAME ... DEPS ...)`), and
configure writes it to advshield-modules.json in the build tree: for every module its direct
dependencies, its files (sources and headers, relative to the source tree) and its static
library. A module may use only itself and the modules it reaches through its declared
dependencies. Two checks, each a CTest test:

  includes  every `#include "advshield/..."` of a module's files names a header of the module
            or of one below it; the declared graph has no cycle.
  symbols   every symbol a module's archive leaves undefined and another module's archive
            defines is defined by a module below it (`nm`): a forward declaration that skips
            the include check still fails here.

Exit code 0 when the layering holds, 1 otherwise (each offence printed with its file).

Usage: scripts/check_layers.py includes SOURCE_DIR MODULES_JSON
       scripts/check_layers.py symbols MODULES_JSON
"""
import json
import os
import re
import subprocess
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s+"(advshield/[^"]+)"', re.M)


def cycle(graph):
    """A cycle of the graph as a list of modules, or None."""
    state = {}

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return path[path.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt, path + [nxt])
                if found:
                    return found
        state[node] = "done"
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n, [n])
            if found:
                return found
    return None


def below(graph):
    """module -> every module it reaches through its declared dependencies."""
    reach = {}

    def visit(m):
        if m not in reach:
            reach[m] = set()
            for d in graph[m]:
                reach[m] |= {d} | visit(d)
        return reach[m]

    for m in graph:
        visit(m)
    return reach


def load(path):
    with open(path) as f:
        modules = json.load(f)
    graph = {m: set(v["deps"]) for m, v in modules.items()}
    problems = []
    for m, deps in sorted(graph.items()):
        for d in sorted(deps - set(graph)):
            problems.append(f"module '{m}' declares '{d}', which is no module (CMakeLists.txt advshield_module)")
    graph = {m: deps & set(graph) for m, deps in graph.items()}
    c = cycle(graph)
    if c:
        problems.append("the declared graph has a cycle: " + " -> ".join(c))
    return modules, graph, problems


def check_includes(source, modules_json):
    modules, graph, problems = load(modules_json)
    if problems:
        return problems, len(modules)
    reach = below(graph)
    owner = {}
    for m, v in modules.items():
        for f in v["files"]:
            owner[f] = m
    root = os.path.join(source, "src", "advshield")
    for dirpath, _, names in os.walk(root):
        for name in names:
            if name.endswith((".h", ".cc")):
                rel = os.path.relpath(os.path.join(dirpath, name), source)
                if rel not in owner:
                    problems.append(f"{rel}: in no module (CMakeLists.txt advshield_module)")
    for rel, m in sorted(owner.items()):
        with open(os.path.join(source, rel)) as f:
            text = f.read()
        for hit in INCLUDE.finditer(text):
            header = "src/" + hit.group(1)
            dep = owner.get(header)
            line = text.count("\n", 0, hit.start()) + 1
            if dep is None:
                problems.append(f"{rel}:{line}: includes {hit.group(1)}, which is in no module")
            elif dep != m and dep not in reach[m]:
                problems.append(f"{rel}:{line}: {m} includes {hit.group(1)} of {dep}, which is not below it "
                                f"(declared: {', '.join(sorted(graph[m])) or 'nothing'})")
    return problems, len(modules)


def symbols(archive):
    """(defined, undefined) global symbol sets of a static library."""
    out = subprocess.run(["nm", "-g", "-P", archive], check=True, capture_output=True, text=True).stdout
    defined, undefined = set(), set()
    for line in out.splitlines():
        parts = line.split()
        if len(parts) < 2 or line.endswith(":"):
            continue
        name, kind = parts[0], parts[1]
        (undefined if kind == "U" else defined).add(name)
    return defined, undefined - defined


def demangle(name):
    try:
        return subprocess.run(["c++filt", name], check=True, capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return name


def check_symbols(modules_json):
    modules, graph, problems = load(modules_json)
    if problems:
        return problems, len(modules)
    reach = below(graph)
    # A module with no archive is declared but not built (learn/ without libtorch).
    table = {m: symbols(v["archive"]) for m, v in modules.items() if v["archive"]}
    definers = {}
    for m, (defined, _) in table.items():
        for s in defined:
            definers.setdefault(s, set()).add(m)
    for m, (_, undefined) in sorted(table.items()):
        offences = {}
        for s in undefined:
            where = definers.get(s)
            if where and not (where & (reach[m] | {m})):
                offences.setdefault(min(where), []).append(s)
        for dep, names in sorted(offences.items()):
            shown = ", ".join(demangle(n) for n in sorted(names)[:3])
            problems.append(f"{m} uses {len(names)} symbol(s) of {dep}, which is not below it: {shown}"
                            f"{' ...' if len(names) > 3 else ''}")
    return problems, len(modules)


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "includes":
        problems, n = check_includes(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 3 and sys.argv[1] == "symbols":
        problems, n = check_symbols(sys.argv[2])
    else:
        print(__doc__.strip().split("\n\n")[-1], file=sys.stderr)
        return 2
    for p in problems:
        print(p)
    print(f"layers ({sys.argv[1]}): {n} modules, {'ok' if not problems else str(len(problems)) + ' problem(s)'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
