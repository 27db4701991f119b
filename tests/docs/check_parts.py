#!/usr/bin/env python3
"""docs/design.md "The parts" against the tree: every source file of the folders it lists
(.hpp, .cpp, .lcm, and the Python package's .py) is named in one of its rows, and every file a
row names exists in that row's folder (a row without a folder is in the folder above it).

    check_parts.py SOURCE_DIR      exit 0 if they match, 1 with the differences
"""
import fnmatch
import pathlib
import re
import sys

# The folders of a table row, and where their files are.
FOLDERS = {
    "include/aldmp/": ["include/aldmp", "src"],
    "src/stepper/": ["src/stepper"],
    "executive/": ["executive/include/aldmp/executive", "executive/src"],
    "daemon/": ["daemon"],
    "tools/": ["tools"],
    "python/": ["python/src", "python/aldmp"],
    "lcmtypes/": ["lcmtypes"],
    "lcmtypes/drake/": ["lcmtypes/drake"],
}
SOURCES = ("*.hpp", "*.cpp", "*.lcm", "*.py")


def section(text: str) -> list[str]:
    lines = text.splitlines()
    start = lines.index("## The parts")
    rows = []
    for line in lines[start + 1:]:
        if line.startswith("## "):
            break
        if line.startswith("| ") and not line.startswith("| folder") and not line.startswith("|---"):
            rows.append(line)
    return rows


def main() -> int:
    root = pathlib.Path(sys.argv[1])
    rows = section((root / "docs/design.md").read_text())
    named: dict[str, list[str]] = {}  # folder key -> names and patterns
    folder = None
    for row in rows:
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        first = re.findall(r"`([^`]+)`", cells[0])
        if first:
            folder = next((f for f in first if f in FOLDERS), None)
            if folder is None:
                print(f"design.md: a row of folders not checked here: {cells[0]}")
                return 1
        if folder is None:
            print("design.md: the first row of 'The parts' names no folder")
            return 1
        named.setdefault(folder, []).extend(re.findall(r"`([^`]+)`", cells[1]))
    problems = []
    for key, dirs in FOLDERS.items():
        files = sorted(p.name for d in dirs for pattern in SOURCES for p in (root / d).glob(pattern))
        names = named.get(key, [])
        for f in files:
            if not any(fnmatch.fnmatch(f, n) for n in names):
                problems.append(f"{key}: {f} is in none of the rows")
        for n in names:
            if not any(fnmatch.fnmatch(f, n) for f in files):
                problems.append(f"{key}: `{n}` names no file in {', '.join(dirs)}")
    for p in problems:
        print("design.md, The parts:", p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
