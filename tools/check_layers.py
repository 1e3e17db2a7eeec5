#!/usr/bin/env python3
"""Checks the real dependency edges against docs/architecture.md's "Crates and layers" table.

Two levels:
- crates: `reindiffuse-core` must not depend (normally or to build) on libtorch's or ROS's crates
  (`cargo tree`), so it builds and tests on a machine without either;
- modules: for every module of each crate, the `crate::X` paths its code uses (comments left out)
  must be exactly the "Uses" cell of its row in the table.

Usage: python3 tools/check_layers.py [--print] (from the repository root; --print shows the
edges found). Exit status 1 on any difference, with what differs.
"""
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CRATES = {"reindiffuse-core": ROOT / "crates/core/src", "reindiffuse": ROOT / "src"}
# Crates the core must build without: libtorch's bindings, the tokenizer, the ROS 2 / DDS stack.
FORBIDDEN_IN_CORE = {"tch", "torch-sys", "tokenizers", "ros2-client", "rustdds", "tokio"}


def modules(src):
    """Top-level modules of a crate: folders with a mod.rs and single-file modules."""
    out = {}
    for p in sorted(src.iterdir()):
        if p.is_dir() and (p / "mod.rs").exists():
            out[p.name] = sorted(p.rglob("*.rs"))
        elif p.suffix == ".rs" and p.stem not in ("lib", "main", "testing"):
            out[p.stem] = [p]
    return out


def uses(files, names):
    found = set()
    for f in files:
        text = "\n".join(
            l for l in f.read_text().splitlines() if not l.lstrip().startswith("//")
        )
        text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
        for m in re.finditer(r"crate::([a-z_]+)", text):
            found.add(m.group(1))
        for m in re.finditer(r"crate::\{([^}]*)\}", text):
            for n in re.findall(r"(?:^|,)\s*([a-z_]+)", m.group(1)):
                found.add(n)
    return found & names


def table():
    """{(crate, module): set of used modules} from the Layers table."""
    doc = (ROOT / "docs/architecture.md").read_text()
    sec = doc.split("## Crates and layers", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in sec.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 3 or not cells[0].startswith("`reindiffuse"):
            continue
        crate = cells[0].strip("`")
        # Backticked names before any parenthesis (which names an item, not an edge); "every
        # module" is every other module the crate sees, "every module but `x`" all but those.
        cell = re.sub(r"\([^)]*\)", "", cells[2])
        names = set(re.findall(r"`([a-z_]+)`", cell))
        used = {"*"} | {"-" + n for n in names} if "every module" in cell else names
        for mod in re.findall(r"`([a-z_]+)`", cells[1]):
            rows[(crate, mod)] = used
    return rows


def main():
    ok = True
    tree = subprocess.run(
        ["cargo", "tree", "-p", "reindiffuse-core", "-e", "normal,build", "--prefix", "none",
         "--locked"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout
    bad = sorted({l.split()[0] for l in tree.splitlines() if l.strip()} & FORBIDDEN_IN_CORE)
    if bad:
        ok = False
        print(f"reindiffuse-core depends on {', '.join(bad)} (cargo tree -p reindiffuse-core -i NAME)")
    rows = table()
    seen = set()
    for crate, src in CRATES.items():
        mods = modules(src)
        names = set(mods)
        if crate == "reindiffuse":
            # The core's modules, re-exported under the same paths, are edges too.
            names |= set(modules(CRATES["reindiffuse-core"]))
        for mod, files in mods.items():
            got = uses(files, names) - {mod}
            seen.add((crate, mod))
            if "--print" in sys.argv:
                print(f"{crate} {mod}: {', '.join(sorted(got)) or '-'}")
            want = rows.get((crate, mod))
            if want is not None and "*" in want:
                want = names - {mod} - {n[1:] for n in want if n.startswith("-")}
            if want is None:
                ok = False
                print(f"docs/architecture.md has no row for {crate} `{mod}` (uses {sorted(got)})")
            elif want != got:
                ok = False
                print(f"{crate} `{mod}`: the table says {sorted(want)}, the code uses {sorted(got)}")
    for key in sorted(set(rows) - seen):
        ok = False
        print(f"docs/architecture.md lists {key[0]} `{key[1]}`, which is not a module")
    if ok:
        print(f"layers: {len(seen)} modules in 2 crates match docs/architecture.md; "
              "reindiffuse-core has no libtorch or ROS dependency")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
