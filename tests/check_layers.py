#!/usr/bin/env python3
"""Checks that no include runs from a lower module to a higher one.

Usage: check_layers.py SOURCE_DIR "LAYER;LAYER;..." where each layer is a space-separated list
of modules, lowest first (SEMMAP_LAYERS of cmake/SemmapLayers.cmake). A file of module m may
include the headers of m and of modules in layers below m's.
"""
import pathlib
import re
import sys

root = pathlib.Path(sys.argv[1])
rank = {}
for i, layer in enumerate(sys.argv[2].split(";")):
    for module in layer.split():
        rank[module] = i

# Where each module's files live.
homes = {"proto": ["proto"], "store": ["server/store"], "app": ["server/app"],
         "http": ["server/http"], "client": ["client/client.cpp", "client/include"],
         "service": ["server/config.cpp", "server/config.h"]}
for module in rank:
    homes.setdefault(module, [f"include/semmap/{module}", f"src/{module}"])

include = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def module_of_include(path):
    m = re.match(r"semmap/([a-z_]+)/", path)
    if m:
        return m.group(1)
    m = re.match(r"(store|app|http)/", path)
    return m.group(1) if m else None


problems = []
checked = 0
for module, places in homes.items():
    for place in places:
        base = root / place
        files = [base] if base.is_file() else sorted(base.rglob("*")) if base.exists() else []
        for f in files:
            if f.suffix not in (".h", ".cpp") or not f.is_file():
                continue
            checked += 1
            for n, line in enumerate(f.read_text().splitlines(), 1):
                m = include.match(line)
                if not m:
                    continue
                used = module_of_include(m.group(1))
                if used is None or used == module:
                    continue
                if used not in rank:
                    problems.append(f"{f.relative_to(root)}:{n}: includes {used}, not in the order")
                elif rank[used] >= rank[module]:
                    problems.append(f"{f.relative_to(root)}:{n}: {module} includes {m.group(1)} "
                                    f"of {used}, which is not below it")

for p in problems:
    print(p)
print(f"{checked} files checked, {len(problems)} includes against the module order")
sys.exit(1 if problems else 0)
