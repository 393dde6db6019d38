#!/usr/bin/env python3
"""Replace the lines between `<!-- BEGIN study:NAME ... -->` and
`<!-- END study:NAME -->` of a Markdown file by standard input (the
generated tables of docs/validation/study/make.sh). Fails, changing
nothing, when the markers are missing.

usage: TABLE_COMMAND | insert.py NAME FILE.md
"""
import sys
from pathlib import Path


def main(name, path):
    p = Path(path)
    lines = p.read_text().splitlines(keepends=True)
    begin = [i for i, l in enumerate(lines) if l.startswith(f"<!-- BEGIN study:{name} ")]
    end = [i for i, l in enumerate(lines) if l.startswith(f"<!-- END study:{name} ")]
    if len(begin) != 1 or len(end) != 1 or end[0] < begin[0]:
        print(f"insert.py: {path} needs one '<!-- BEGIN study:{name} ...' line and one "
              f"'<!-- END study:{name} -->' line after it", file=sys.stderr)
        return 2
    body = sys.stdin.read()
    if not body.endswith("\n"):
        body += "\n"
    out = lines[: begin[0] + 1] + ["\n", body, "\n"] + lines[end[0]:]
    p.write_text("".join(out))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
