"""Whether two `gpdmp report` runs computed the same: their data.json files compared
value by value, apart from the fields that say how and how fast the run was made
(`elapsed_s`, `command`). Prints the differing paths; exit status 1 when any differ.

    python tests/tools/same_report.py REPORT_A REPORT_B   (folders or data.json files)
"""

import argparse
import json
import sys
from pathlib import Path

# Wall time of the run and the command line (thread count, output folder).
RUN_FIELDS = ("elapsed_s", "command")


def load(path):
    path = Path(path)
    return json.loads((path / "data.json" if path.is_dir() else path).read_text())


def differences(a, b, ignore=RUN_FIELDS, where="$"):
    """Paths at which `a` and `b` differ; top-level keys in `ignore` are skipped."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            if where == "$" and key in ignore:
                continue
            if key not in a or key not in b:
                out.append(f"{where}.{key}: only in {'b' if key not in a else 'a'}")
            else:
                out += differences(a[key], b[key], ignore, f"{where}.{key}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} items against {len(b)}"]
        out = []
        for k, (x, y) in enumerate(zip(a, b)):
            out += differences(x, y, ignore, f"{where}[{k}]")
        return out
    # Exact: the same computation gives the same floats.
    return [] if type(a) is type(b) and a == b else [f"{where}: {a!r} against {b!r}"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a")
    parser.add_argument("b")
    args = parser.parse_args(argv)
    found = differences(load(args.a), load(args.b))
    for line in found[:50]:
        print(line)
    if len(found) > 50:
        print(f"... {len(found) - 50} more")
    print("same" if not found else f"{len(found)} differences")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
