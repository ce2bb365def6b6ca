#!/usr/bin/env python3
"""The include direction of the source tree, checked against the CMake targets.

Each folder of the product is one library target (inclino_library() or add_library() in its
CMakeLists.txt). The targets' links (target_link_libraries, inclino_library's DEPS) must form
a graph without cycles, and every `#include "dir/file.hpp"` of a source file must name a header
of its own target or of one its target reaches through those links: an include upward, or
sideways into a layer not linked, fails. A main.cpp belongs to its add_executable() target.

usage: check_layers.py SOURCE_ROOT      exit 0 when the tree is layered, 1 with each violation
"""
import os
import re
import sys

PRODUCT = ["calib", "sim", "protocol", "crypto", "bus", "app", "device", "gateway"]
CALL = re.compile(r"\b(inclino_library|add_library|add_executable|target_link_libraries)\s*\(([^)]*)\)", re.S)
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
KEYWORDS = {"PUBLIC", "PRIVATE", "INTERFACE", "STATIC"}


def parse(root):
    """Returns (folder -> target, target -> set of linked targets, main.cpp path -> target)."""
    folder_target, links, mains = {}, {}, {}
    for top in PRODUCT:
        for dirpath, _, files in os.walk(os.path.join(root, top)):
            if "CMakeLists.txt" not in files:
                continue
            rel = os.path.relpath(dirpath, root)
            text = re.sub(r"#.*", "", open(os.path.join(dirpath, "CMakeLists.txt")).read())
            for kind, args in CALL.findall(text):
                words = args.split()
                if not words:
                    continue
                name, rest = words[0], [w for w in words[1:] if w not in KEYWORDS]
                links.setdefault(name, set())
                if kind == "inclino_library":
                    folder_target[rel] = name
                    links[name].update(rest)
                elif kind == "add_library" and "INTERFACE" not in words[1:2]:
                    folder_target.setdefault(rel, name)
                elif kind == "add_executable" and "main.cpp" in rest:
                    mains[os.path.join(rel, "main.cpp")] = name
                elif kind == "target_link_libraries":
                    links[name].update(rest)
    return folder_target, links, mains


def reach(links, start):
    seen, todo = set(), [start]
    while todo:
        t = todo.pop()
        for d in links.get(t, ()):
            if d not in seen:
                seen.add(d)
                todo.append(d)
    return seen


def find_cycle(links):
    state = {}

    def visit(t, path):
        state[t] = 1
        for d in links.get(t, ()):
            if d not in links:
                continue
            if state.get(d) == 1:
                return path[path.index(d):] + [d] if d in path else [t, d]
            if d not in state:
                c = visit(d, path + [d])
                if c:
                    return c
        state[t] = 2
        return None

    for t in sorted(links):
        if t not in state:
            c = visit(t, [t])
            if c:
                return c
    return None


def main():
    root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else ".")
    folder_target, links, mains = parse(root)
    errors = []
    cycle = find_cycle(links)
    if cycle:
        errors.append("cycle in the target links: " + " -> ".join(cycle))
    checked = 0
    for folder, target in sorted(folder_target.items()):
        for name in sorted(os.listdir(os.path.join(root, folder))):
            path = os.path.join(folder, name)
            if not name.endswith((".cpp", ".hpp")) or not os.path.isfile(os.path.join(root, path)):
                continue
            owner = mains.get(path, target)
            allowed = reach(links, owner) | {owner}
            for inc in INCLUDE.findall(open(os.path.join(root, path)).read()):
                inc_folder = os.path.dirname(inc)
                inc_target = folder_target.get(inc_folder)
                checked += 1
                if inc_target is None:
                    if inc_folder.split("/")[0] in PRODUCT:
                        errors.append(f"{path}: includes {inc}, whose folder is no library target")
                    continue
                if inc_target not in allowed:
                    errors.append(f"{path} ({owner}) includes {inc} ({inc_target}), "
                                  f"which {owner} does not link")
    for e in errors:
        print(e)
    print(f"{len(folder_target)} library folders, {checked} includes checked, "
          f"{len(errors)} violations")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
