#!/usr/bin/env python3
"""Checks the library's layering (docs/architecture.md "Module graph").

Every module of src/advshield/ may include only the modules declared below for it; the
declared graph must have no cycle. A new edge is a decision: add it here and to the graph in
docs/architecture.md. Exit code 0 when the includes keep to the graph, 1 otherwise (each
offending include is printed with its file and line).

Usage: scripts/check_layers.py [SOURCE_DIR]
"""
import os
import re
import sys

# module -> the modules it may include (besides itself), lowest layers first.
ALLOWED = {
    "core": set(),
    "io": {"core"},
    "spec": {"core"},
    "bo": {"core"},
    "forest": {"core", "io"},
    "envs": {"core", "io", "spec"},
    "policy": {"core", "io", "envs"},
    "rollout": {"core", "envs", "policy", "spec"},
    "report": {"core", "io"},
    "attack": {"core", "io", "spec", "bo", "forest", "envs", "policy", "rollout"},
    "shield": {"core", "io", "spec", "forest", "envs", "policy", "attack"},
    "eval": {"core", "io", "attack", "shield"},
    "ceiling": {"core", "io", "spec", "envs", "policy", "rollout", "attack", "eval"},
    "fallback": {"core", "io", "spec", "envs", "policy", "ceiling"},
    "learn": {"core", "io", "envs", "policy", "shield"},
    "pipeline": {"core", "io", "bo", "forest", "envs", "attack", "shield", "eval", "ceiling", "fallback", "learn"},
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"advshield/(\w+)/', re.M)


def cycle(graph):
    """A cycle of the graph as a list of modules, or None."""
    state = {}

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return path[path.index(nxt):] + [nxt] if nxt in path else path + [nxt]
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


def main():
    source = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    root = os.path.join(source, "src", "advshield")
    problems = []
    c = cycle(ALLOWED)
    if c:
        problems.append("the declared graph has a cycle: " + " -> ".join(c))
    modules = sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d)))
    for module in modules:
        if module not in ALLOWED:
            problems.append(f"module '{module}' is not in the declared graph (scripts/check_layers.py)")
            continue
        for dirpath, _, files in os.walk(os.path.join(root, module)):
            for name in sorted(files):
                if not name.endswith((".h", ".cc")):
                    continue
                path = os.path.join(dirpath, name)
                with open(path) as f:
                    text = f.read()
                for m in INCLUDE.finditer(text):
                    dep = m.group(1)
                    if dep != module and dep not in ALLOWED[module]:
                        line = text.count("\n", 0, m.start()) + 1
                        problems.append(f"{os.path.relpath(path, source)}:{line}: {module} includes {dep}, "
                                        f"which is not below it (allowed: {', '.join(sorted(ALLOWED[module]))})")
    for p in problems:
        print(p)
    print(f"layers: {len(modules)} modules, {'ok' if not problems else str(len(problems)) + ' problem(s)'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
