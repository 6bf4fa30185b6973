#!/usr/bin/env python3
"""docs/results/ keeps what the docs cite, and only that (the rule is in docs/RESULTS.md,
"What docs/results/ keeps"):
  - every folder directly under docs/results/ is cited as `docs/results/<folder>` (or
    its files) by a Markdown file in docs/ or the README;
  - every `docs/results/...` path a Markdown file cites exists (a glob such as
    `study60k_if05*` must match something);
  - every relative link or picture `](results/...)` in docs/*.md exists;
  - no file under docs/results/ is larger than 2 MB.
Usage: results_test.py SOURCE_DIR"""
import glob
import os
import re
import sys

root = sys.argv[1]
results = os.path.join(root, "docs", "results")
limit = 2 * 1024 * 1024
docs = [os.path.join(root, "README.md")] + sorted(glob.glob(os.path.join(root, "docs", "*.md")))
text = {d: open(d, encoding="utf-8").read() for d in docs}
failures = []

cited = set()
for doc, body in text.items():
    for m in re.finditer(r"docs/results/([A-Za-z0-9_.*/{},-]+)", body):
        path = m.group(1).rstrip(".,;:)")
        brace = re.search(r"\{([^}]*)\}", path)  # `twin_{paper,layout1}.png`: each name
        if brace:
            for alt in brace.group(1).split(","):
                whole = path[: brace.start()] + alt + path[brace.end():]
                if not glob.glob(os.path.join(results, whole)):
                    failures.append(f"{os.path.relpath(doc, root)} cites docs/results/{whole}, which does not exist")
            cited.add(path.split("/")[0])
            continue
        top = path.split("/")[0]
        if "*" in top:
            cited.update(os.path.basename(p) for p in glob.glob(os.path.join(results, top)))
        else:
            cited.add(top)
        full = os.path.join(results, path)
        if not glob.glob(full):
            failures.append(f"{os.path.relpath(doc, root)} cites docs/results/{path}, which does not exist")

# Links and pictures in docs/*.md are relative to docs/: `![...](results/x/fig13.png)`.
for doc, body in text.items():
    for m in re.finditer(r"\]\((results/[^)\s]+)\)", body):
        target = os.path.join(os.path.dirname(doc), m.group(1))
        if not os.path.exists(target):
            failures.append(f"{os.path.relpath(doc, root)} links {m.group(1)}, which does not exist")

for entry in sorted(os.listdir(results)):
    if os.path.isdir(os.path.join(results, entry)) and entry not in cited:
        failures.append(f"docs/results/{entry}/ is cited by no doc: cite it, or remove it")

for dirpath, _, files in os.walk(results):
    for f in files:
        p = os.path.join(dirpath, f)
        if os.path.getsize(p) > limit:
            failures.append(f"{os.path.relpath(p, root)} is {os.path.getsize(p) / 2**20:.1f} MB, over the 2 MB limit")

for f in failures:
    print("results_test:", f)
print(f"results_test: {len(os.listdir(results))} result folders, {len(failures)} problem(s)")
sys.exit(1 if failures else 0)
