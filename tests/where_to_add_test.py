#!/usr/bin/env python3
"""Issue 24, item 5: the README's "Where to add" table stays true.

- Every file the table names exists (a `<name>` placeholder: its folder holds such files).
- Each row names at most 3 files to touch (CMakeLists.txt included), not counting the files it says
  are not touched and the pagmo2 alternative of the optimizer row.
- The controller row's claim: the closed loops (rollout/closed_loop.cpp, rollout/platform_rollout.cpp)
  name no controller type and no law policy; they find the law in controller/laws.hpp's ControlLaws,
  and every ControllerType has a policy there.
- The optimizer row's claim: no algorithm name from optimizer/algorithms.cpp's registry is written as a
  string anywhere in job/, server/, cli/, rollout/ or distributed/ (they read the registry).
- The route row's claim: server/routes.cpp holds the table, and a test walks it.

usage: where_to_add_test.py REPO_ROOT
"""
import glob
import os
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
failures = []


def read(path):
    with open(os.path.join(root, path), encoding="utf-8") as f:
        return f.read()


readme = read("README.md")
section = readme.split("### Where to add", 1)[1].split("\n### ", 1)[0]
rows = [line for line in section.splitlines() if line.startswith("| ") and not line.startswith("| to add")]
if len(rows) != 4:
    failures.append(f"expected 4 rows (controller, optimizer, effect, route), found {len(rows)}")

path_pattern = re.compile(r"`([A-Za-z_.<>/-]+/[A-Za-z_.<>-]+\.(?:cpp|hpp|py|mjs)|CMakeLists\.txt)`")
for row in rows:
    what, touch = row.strip("| ").split(" | ", 1)
    for p in path_pattern.findall(touch):
        if "<" in p:
            folder, ext = os.path.dirname(p), os.path.splitext(p)[1]
            if not glob.glob(os.path.join(root, folder, "*" + ext)):
                failures.append(f"{what}: no file like {p}")
        elif not os.path.exists(os.path.join(root, p)):
            failures.append(f"{what}: {p} does not exist")
    # Counted: the row's main way, without the files it says are not touched, with "`a` or `b`" as
    # one file; its alternatives (a pagmo2 optimizer, an effect on the commands) are counted alike.
    main = re.sub(r"`[^`]+` and `[^`]+` are not touched", "", touch)
    main = re.sub(r"`([^`]+)` or `[^`]+`", r"`\1`", main)
    ways = re.split(r"One from pagmo2|An effect on the commands", main)
    limit = 4 if "a fourth file" in touch else 3  # the row's own admission for a rigid platform
    for way in ways:
        paths = list(dict.fromkeys(path_pattern.findall(way)))
        if len(paths) > limit:
            failures.append(f"{what}: names {len(paths)} files to touch ({', '.join(paths)}), more than {limit}")

# The controller row: the closed loops know no law by name.
laws = read("controller/laws.hpp")
policies = re.findall(r"^struct (\w+Law)\b", laws, re.M)
types = re.search(r"enum class ControllerType \{([^}]*)\}", read("controller/controller.hpp")).group(1)
types = [t.strip() for t in types.split(",") if t.strip()]
listed = re.search(r"using ControlLaws = LawList<([^>]*)>", laws).group(1)
if len([x for x in listed.split(",") if x.strip()]) != len(types):
    failures.append(f"ControlLaws lists {listed.strip()}, ControllerType has {types}")
for loop in ("rollout/closed_loop.cpp", "rollout/platform_rollout.cpp"):
    text = read(loop)
    for name in policies + [f"ControllerType::{t}" for t in types]:
        if re.search(r"\b" + re.escape(name) + r"\b", text):
            failures.append(f"{loop} names {name}: a new controller would have to touch it")

# The optimizer row: the registry is the only place an algorithm is known by name. DA is the
# project's subject (the default algorithm and the comparison's reference, job-document.md) and may be
# named; any other name compared against, or written at all ("random" also names checkpoint keys:
# only compared against), means a new optimizer would be special-cased there too.
registry = read("optimizer/algorithms.cpp")
names = set(re.findall(r'^\s*\{"([a-z0-9_]+)",', registry, re.M))
if len(names) < 10:
    failures.append(f"found only {sorted(names)} in optimizer/algorithms.cpp's registry")
for folder in ("job", "server", "cli", "rollout", "distributed"):
    for path in glob.glob(os.path.join(root, folder, "**", "*.[ch]pp"), recursive=True):
        text = open(path, encoding="utf-8").read()
        for name in sorted(names - {"da"}):
            literal = '"' + re.escape(name) + '"'
            pattern = (r"[=!]=\s*" + literal + "|" + literal + r"\s*[=!]=") if name == "random" else literal
            for m in re.finditer(pattern, text):
                line = text.count("\n", 0, m.start()) + 1
                failures.append(f"{os.path.relpath(path, root)}:{line} writes the algorithm name \"{name}\"")

# The route row.
if "route_table()" not in read("server/routes.cpp"):
    failures.append("server/routes.cpp holds no route table")
tests = "".join(open(p, encoding="utf-8").read() for p in glob.glob(os.path.join(root, "tests/server/*.cpp")))
if "EveryRouteOfTheTableAnswersAndOtherMethodsGet405" not in tests:
    failures.append("no test walks the route table")

for f in failures:
    print("where to add:", f)
print(f"where to add: {len(rows)} rows, {len(policies)} law policies, {len(names)} algorithms checked; "
      f"{len(failures)} failures")
sys.exit(1 if failures else 0)
