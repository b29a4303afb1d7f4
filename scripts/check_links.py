#!/usr/bin/env python3
"""Check the documentation's links: every relative link (and image) in
README.md, docs/*.md, bags/README.md and scripts/README.md resolves to a file
or folder inside the repository, every #anchor to a heading of its target
page (GitHub's slug rule), and no page points outside the repository.

    scripts/check_links.py          # the pages: one line per bad link, exit 1 if any
    scripts/check_links.py --repo   # also: no tracked file names a file outside the repository
"""
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", ROOT / "bags" / "README.md", ROOT / "scripts" / "README.md",
         *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
# a relative path that climbs folders ("../" once or more): it must stay inside the repository
CLIMB = re.compile(r"(?<![\w./])((?:\.\./)+[\w.-][\w./-]*)")


def outside(path: Path, lines) -> list:
    """`file:line: ...` for each relative path in `lines` that, read from the
    folder of `path`, leads out of the repository."""
    found = []
    for lineno, line in enumerate(lines, 1):
        for m in CLIMB.finditer(line):
            dest = (path.parent / m.group(1)).resolve()
            if ROOT not in dest.parents and dest != ROOT:
                found.append(f"{path.relative_to(ROOT)}:{lineno}: names a file outside the "
                             f"repository: {m.group(1)}")
    return found


def slug(heading: str) -> str:
    text = re.sub(r"[`*_]{2,}|`", "", heading.strip()).lower()
    text = "".join(c for c in text if c.isalnum() or c in " -_")
    return text.replace(" ", "-")


def anchors(page: Path) -> set:
    found, seen, fence = set(), {}, False
    for line in page.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fence = not fence
        if fence or not line.startswith("#"):
            continue
        s = slug(line.lstrip("#"))
        n = seen.get(s, 0)
        seen[s] = n + 1
        found.add(s if n == 0 else f"{s}-{n}")
    return found


def main() -> int:
    bad, count = [], 0
    for page in PAGES:
        if not page.is_file():
            continue
        text = page.read_text(encoding="utf-8")
        rel = page.relative_to(ROOT)
        bad += outside(page, text.splitlines())
        for m in LINK.finditer(text):
            target = m.group(1)
            lineno = text.count("\n", 0, m.start()) + 1
            if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
                continue
            count += 1
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            if ROOT not in dest.parents and dest != ROOT:
                bad.append(f"{rel}:{lineno}: {target} leaves the repository")
            elif not dest.exists():
                bad.append(f"{rel}:{lineno}: {target} does not exist")
            elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                bad.append(f"{rel}:{lineno}: {target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    if "--repo" in sys.argv[1:]:
        files = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True,
                               text=True, check=True).stdout.split()
        for name in files:
            path = ROOT / name
            if path in PAGES or not path.is_file():
                continue
            try:
                lines = path.read_text(encoding="utf-8").splitlines()
            except UnicodeDecodeError:
                continue  # binary (bags, plots)
            bad += outside(path, lines)
    for b in bad:
        print(b)
    print(f"{count} links checked, {len(bad)} bad")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
