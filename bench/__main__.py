"""Run every benchmark (``make bench``): one JSON object per line per figure."""
import importlib
import pkgutil
import sys
from pathlib import Path


def main() -> int:
    names = sorted(m.name for m in pkgutil.iter_modules([str(Path(__file__).parent)])
                   if m.name.startswith("bench_"))
    only = sys.argv[1:]
    for name in names:
        if only and name not in only and name.removeprefix("bench_") not in only:
            continue
        mod = importlib.import_module(f"bench.{name}")
        mod.main()
    return 0


if __name__ == "__main__":
    sys.exit(main())
