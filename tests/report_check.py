#!/usr/bin/python3
"""Checks the teaching pages of a report against the data they were rendered from.

    report_check.py numbers DIR                 every quoted number comes from DIR/data
    report_check.py commands DIR ODESTUDY [--sweeps full|quick|skip]
                                                every figure's command runs (exit 0, writes
                                                its files) in a scratch directory

numbers: for each page P.md, P.numbers.json lists every number its paragraphs quote, with its
source (data file and JSON path or CSV cell, or a formula over such sources), and every text
of the data it quotes (a verdict's reason). Each source is re-read here, the value recomputed
and formatted with the recorded format, and the text must equal the recorded one and appear on
the page. Then the page's prose before the appendix (not its tables, code spans or image
lines) is scanned: a decimal number (1.5, 2e-3) that is neither a recorded number, nor inside
a quoted text, nor one of the notes' constants the page declares fails the check, so no number
can be typed into the text by hand. Every figure must have its commands on the lines
under it, and each must be a job of DIR/data/jobs.json.

commands: runs the distinct commands of all figures with `odestudy` replaced by the given
binary, two at a time, each in its own scratch directory. `odestudy run` commands run as
printed; the sweeps (convergence, stability, energy) as printed (--sweeps full, the default),
with --quick appended where they lack it (--sweeps quick: the quick variant with the same
flags), or not at all (--sweeps skip). Exit code 0 when all pass.
"""
import csv
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reports"))
from formulas import evaluate  # noqa: E402  (the names a page's formulas may use)

DECIMAL = re.compile(r"(?<![\w.])(?:\d+\.\d+(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)(?!\w)")
SWEEPS = ("convergence", "stability", "energy")


class Files:
    def __init__(self, data):
        self.data, self.cache = data, {}

    def load(self, name):
        if name not in self.cache:
            with open(os.path.join(self.data, name)) as f:
                if name.endswith(".json"):
                    self.cache[name] = json.load(f)
                else:
                    rows = list(csv.reader(f))
                    self.cache[name] = {h: [float(r[i]) for r in rows[1:]]
                                        for i, h in enumerate(rows[0])}
        return self.cache[name]

    def resolve(self, source):
        if "expr" in source:
            return evaluate(source["expr"], {k: self.resolve(v) for k, v in source["args"].items()})
        value = self.load(source["file"])
        for step in source["path"]:
            if isinstance(step, dict):
                hits = [v for v in value if all(v.get(k) == m for k, m in step["where"].items())]
                if len(hits) != 1:
                    raise ValueError(f"{source['file']}: {len(hits)} elements match {step}")
                value = hits[0]
            else:
                value = value[step]
        return value


def prose(markdown):
    """The lines of running text before the appendix (whose tables and captions are the data
    files printed): no tables, headings, images, comments; code spans removed."""
    out = []
    for line in markdown.split("\n## Appendix")[0].splitlines():
        s = line.strip()
        if not s or s.startswith(("|", "#", "![", "<!--")):
            continue
        out.append(re.sub(r"`[^`]*`", "", s))
    return out


def check_numbers(root):
    problems, pages = [], 0
    files = Files(os.path.join(root, "data"))
    for manifest_name in sorted(os.listdir(root)):
        if not manifest_name.endswith(".numbers.json"):
            continue
        pages += 1
        with open(os.path.join(root, manifest_name)) as f:
            manifest = json.load(f)
        page = manifest["page"]
        with open(os.path.join(root, page)) as f:
            text = f.read()
        allowed = set()
        for n in manifest["numbers"]:
            try:
                value = files.resolve(n["source"])
                again = format(value, n["format"])
            except Exception as e:  # a missing file, path or a formula that fails
                problems.append(f"{page}: {n['text']}: cannot recompute from {n['source']}: {e!r}")
                continue
            if again != n["text"]:
                problems.append(f"{page}: quotes {n['text']}, the data give {again} "
                                f"({n['source']})")
            if n["text"] not in text:
                problems.append(f"{page}: {n['text']} is recorded but not on the page")
            allowed.update({n["text"], n["text"].lstrip("-")})
        for q in manifest["strings"]:
            try:
                again = files.resolve(q["source"])
            except Exception as e:
                problems.append(f"{page}: cannot re-read the quoted text {q['source']}: {e!r}")
                continue
            if again != q["text"]:
                problems.append(f"{page}: quotes \"{q['text']}\", the data say \"{again}\"")
            if q["text"] not in text:
                problems.append(f"{page}: the quoted text \"{q['text'][:60]}\" is not on the page")
            allowed.update(DECIMAL.findall(q["text"]))
        for c in manifest["notes_constants"]:
            if c["text"] not in text:
                problems.append(f"{page}: the constant {c['text']} ({c['why']}) is not on the page")
            allowed.add(c["text"])
        for line in prose(text):
            for token in DECIMAL.findall(line):
                if token not in allowed:
                    problems.append(f"{page}: the number {token} in \"{line[:90]}...\" comes "
                                    "from no data file")
        jobs = {j["command"] for j in files.load("jobs.json")}
        lines = text.splitlines()
        for fig in manifest["figures"]:
            if not fig["commands"]:
                problems.append(f"{page}: {fig['figure']} has no command")
            for c in fig["commands"]:
                if c not in jobs:
                    problems.append(f"{page}: the command `{c}` is not a job of the report")
            if fig["figure"] is None:
                continue
            image = next((i for i, l in enumerate(lines) if f"]({fig['figure']})" in l), None)
            if image is None:
                problems.append(f"{page}: {fig['figure']} is not on the page")
                continue
            under = [l.strip() for l in lines[image + 1:image + 2 + 2 * len(fig["commands"])]
                     if l.strip()]
            if under != [f"`{c}`" for c in fig["commands"]]:
                problems.append(f"{page}: the lines under {fig['figure']} are not its commands")
    if pages == 0:
        problems.append(f"{root}: no *.numbers.json beside the pages")
    return problems


def run_command(command, odestudy, sweeps):
    args = shlex.split(command)
    output = None
    if ">" in args:
        output = args[args.index(">") + 1]
        args = args[:args.index(">")]
    args[0] = os.path.abspath(odestudy)  # the command runs in its scratch directory
    if sweeps == "quick" and args[1] in SWEEPS and "--quick" not in args:
        args.append("--quick")
    files = [args[i + 1] for i, a in enumerate(args) if a in ("--trajectory", "--csv", "--surface", "--cut")]
    files += [os.path.splitext(args[i + 1])[0] + ".triangles.csv"
              for i, a in enumerate(args) if a == "--surface"]
    with tempfile.TemporaryDirectory(prefix="odestudy_command_") as scratch:
        with open(os.path.join(scratch, output or "stdout"), "w") as out:
            r = subprocess.run(args, cwd=scratch, stdout=out, stderr=subprocess.PIPE, text=True)
        missing = [f for f in files if not os.path.exists(os.path.join(scratch, f))]
        if output and os.path.getsize(os.path.join(scratch, output)) == 0:
            missing.append(output)
    if r.returncode != 0:
        return f"`{command}` exited with {r.returncode}: {r.stderr.strip()[:300]}"
    if missing:
        return f"`{command}` did not write {', '.join(missing)}"
    return None


def check_commands(root, odestudy, sweeps):
    commands = []
    for name in sorted(os.listdir(root)):
        if name.endswith(".numbers.json"):
            with open(os.path.join(root, name)) as f:
                for fig in json.load(f)["figures"]:
                    commands += [c for c in fig["commands"] if c not in commands]
    if sweeps == "skip":
        commands = [c for c in commands if shlex.split(c)[1] not in SWEEPS]
    if not commands:
        return [f"{root}: no figure commands"]
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = pool.map(lambda c: run_command(c, odestudy, sweeps), commands)
    problems = [r for r in results if r]
    print(f"{len(commands)} commands run, {len(problems)} failed")
    return problems


def main():
    if len(sys.argv) >= 3 and sys.argv[1] == "numbers":
        problems = check_numbers(sys.argv[2])
    elif len(sys.argv) in (4, 6) and sys.argv[1] == "commands" and (
            len(sys.argv) == 4 or (sys.argv[4] == "--sweeps" and sys.argv[5] in ("full", "quick", "skip"))):
        problems = check_commands(sys.argv[2], sys.argv[3], sys.argv[5] if len(sys.argv) == 6 else "full")
    else:
        print(__doc__, file=sys.stderr)
        return 2
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
