#!/usr/bin/env python3
"""Which dependencies get other features in the test build than in the plain
build of the node binaries (`cargo test` versus `cargo build --bins`).

Each such crate, and everything that depends on it, is compiled twice by
scripts/test.sh and colcon's build would compile it again; ros_common/Cargo.toml
("Feature pins") lists the pins that keep the two builds one. Prints one line a
crate that differs (its features in the plain build -> in the test build) and
exits 1 if there is any; needs only `cargo tree` (nothing is compiled).

    scripts/featdiff.py
"""
import subprocess
import sys


def features(edges: str) -> dict[str, set[str]]:
    out = subprocess.run(
        ["cargo", "tree", "--workspace", "-e", edges, "-f", "{p}|{f}", "--prefix", "none",
         "--offline", "--no-dedupe"],
        capture_output=True, text=True, check=True).stdout
    found: dict[str, set[str]] = {}
    for line in out.splitlines():
        if "|" in line:
            package, feats = line.split("|", 1)
            found.setdefault(package.strip(), set()).add(feats.replace(" (*)", "").strip())
    return found


def main() -> int:
    plain, test = features("normal,build"), features("normal,build,dev")
    differ = [(p, plain[p], test[p]) for p in sorted(plain) if p in test and plain[p] != test[p]]
    for package, a, b in differ:
        print(f"{package}: {sorted(a)} -> {sorted(b)}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
