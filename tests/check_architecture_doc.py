#!/usr/bin/env python3
"""docs/architecture.md's module table says what src/CMakeLists.txt builds.

Reads the table rows "| `module` | dep, dep | ..." of the architecture document and compares each
module's direct dependencies with the graph the build declares (facet_module(... DEPENDS ...), passed
as "name=dep,dep|name=..."). A module missing on either side, or a different set of dependencies,
fails with one line per difference.

usage: check_architecture_doc.py ARCHITECTURE_MD GRAPH
"""
import re
import sys


def doc_graph(path):
    graph = {}
    for line in open(path, encoding="utf-8"):
        m = re.match(r"^\|\s*`(\w+)`\s*\|([^|]*)\|", line)
        if not m:
            continue
        deps = m.group(2).strip()
        graph[m.group(1)] = set() if deps in ("—", "-", "") else {d.strip() for d in deps.split(",")}
    return graph


def build_graph(text):
    graph = {}
    for entry in text.split("|"):
        name, _, deps = entry.partition("=")
        graph[name.strip()] = {d for d in deps.split(",") if d}
    return graph


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    doc = doc_graph(sys.argv[1])
    build = build_graph(sys.argv[2])
    problems = []
    for name in sorted(set(doc) | set(build)):
        if name not in doc:
            problems.append(f"module {name} is built (depends on {', '.join(sorted(build[name])) or 'nothing'}) "
                            "but the document's table has no row for it")
        elif name not in build:
            problems.append(f"the document's table has module {name}, which src/CMakeLists.txt does not build")
        elif doc[name] != build[name]:
            problems.append(f"module {name}: the document says it depends on {', '.join(sorted(doc[name])) or 'nothing'}, "
                            f"the build on {', '.join(sorted(build[name])) or 'nothing'}")
    for p in problems:
        print(p)
    if problems:
        print(f"{len(problems)} difference(s) between {sys.argv[1]} and the build's module graph")
        return 1
    print(f"{sys.argv[1]}: {len(build)} modules, each with the dependencies the build declares")
    return 0


if __name__ == "__main__":
    sys.exit(main())
