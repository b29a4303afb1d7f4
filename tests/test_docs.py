"""The documentation stands alone: every relative link and #anchor in
README.md, docs/*.md, bags/README.md and scripts/README.md resolves inside the
repository, and no tracked file names a path outside it (scripts/check_links.py)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_every_documentation_link_resolves_inside_the_repository():
    # --repo: no tracked file, code included, names a path outside the repository either
    out = subprocess.run([sys.executable, str(ROOT / "scripts/check_links.py"), "--repo"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    checked = int(out.stdout.split()[-5])
    assert checked > 50, out.stdout  # the pages were found and read


def test_the_checker_finds_a_broken_link(tmp_path):
    # the checker itself can fail: a copy of the tree with one bad link
    (tmp_path / "scripts").mkdir()
    (tmp_path / "docs").mkdir()
    (tmp_path / "scripts/check_links.py").write_text((ROOT / "scripts/check_links.py").read_text())
    (tmp_path / "docs/a.md").write_text("# A\n\n[ok](a.md#a) [bad](missing.md) [anchor](a.md#b)\n")
    climb = "../" * 2 + "elsewhere/notes.txt"  # a plain-text path two folders above the tree
    (tmp_path / "README.md").write_text(f"[up](../outside.md) and a path {climb}\n")
    out = subprocess.run([sys.executable, str(tmp_path / "scripts/check_links.py")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1, out.stdout
    for expected in ("missing.md does not exist", "no heading #b", "leaves the repository",
                     "names a file outside the repository"):
        assert expected in out.stdout, out.stdout
    assert "a.md#a" not in out.stdout
