#!/usr/bin/env python3
"""The README's examples run as written. For every ```sh block of README.md:
  - `bash -n` parses it;
  - no command starts with an option (a `\\` continuation broken by a comment leaves the next
    line as a command of its own: `--contacts-csv x.csv`);
  - every `build/bin/ddq ...` command names a real subcommand and real options: it is run with
    --help appended (CLI11 checks every option before it prints help) and must exit 0, or fail
    only on a value that needs the reader's own files or numbers (a placeholder like SEED, a
    snapshot the example makes first).
Usage: readme_test.py README DDQ_BINARY"""
import re
import shlex
import subprocess
import sys

readme, ddq = sys.argv[1], sys.argv[2]
text = open(readme, encoding="utf-8").read()
blocks = re.findall(r"^```sh\n(.*?)^```", text, flags=re.S | re.M)
failures = []
commands = 0
for n, block in enumerate(blocks, 1):
    p = subprocess.run(["bash", "-n"], input=block, text=True, capture_output=True)
    if p.returncode != 0:
        failures.append(f"sh block {n} does not parse: {p.stderr.strip()}")
        continue
    # Logical lines: a trailing backslash joins the next line.
    logical, cur = [], ""
    for line in block.splitlines():
        if line.endswith("\\"):
            cur += line[:-1] + " "
            continue
        logical.append(cur + line)
        cur = ""
    for line in logical:
        code = line.split(" #", 1)[0].strip() if not line.lstrip().startswith("#") else ""
        if not code:
            continue
        if code.startswith("-"):
            failures.append(f"sh block {n}: a command starts with an option "
                            f"(a broken continuation?): {code!r}")
            continue
        words = shlex.split(code, comments=True)
        while words and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", words[0]):
            words = words[1:]  # VAR=value prefixes
        if not words or words[0] != "build/bin/ddq":
            continue
        if any(w in ("|", "&", "&&", ";") or w.endswith("&") for w in words):
            words = words[: next(i for i, w in enumerate(words)
                                 if w in ("|", "&", "&&", ";") or w.endswith("&"))]
        commands += 1
        p = subprocess.run([ddq] + words[1:] + ["--help"], capture_output=True, text=True)
        placeholder = re.search(r"Could not convert|File does not exist|Directory does not exist",
                                p.stderr)
        if p.returncode != 0 and not placeholder:
            failures.append(f"sh block {n}: `{' '.join(words)}` is refused: "
                            f"{(p.stderr or p.stdout).strip().splitlines()[-1:]}")
print(f"README: {len(blocks)} sh blocks, {commands} ddq commands checked")
for f in failures:
    print("FAIL:", f)
sys.exit(1 if failures else 0)
