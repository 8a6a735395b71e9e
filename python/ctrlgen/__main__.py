"""python3 -m ctrlgen build SPEC [--laws NAME,...] [--double-only] [--cache DIR] [--generator EXE]:
build (or find in the cache) the Python module of SPEC and print where it is."""

import argparse
import sys

from .build import BuildError, build


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m ctrlgen", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    b = commands.add_parser("build", help="generate, compile and cache the Python module of a spec")
    b.add_argument("spec", help="the spec (TOML)")
    b.add_argument("--laws", help="the controllers and observers to bind, comma-separated (default all)")
    b.add_argument("--double-only", action="store_true", help="leave out the float module f32")
    b.add_argument("--cache", help="cache folder (default: $CTRLGEN_CACHE or ~/.cache/ctrlgen/python)")
    b.add_argument("--generator", help="the ctrlgen executable (default: $CTRLGEN_EXE, the build tree's, or PATH's)")
    args = parser.parse_args(argv)
    try:
        laws = args.laws.split(",") if args.laws else None
        module = build(args.spec, laws=laws, double_only=args.double_only, cache=args.cache, generator=args.generator)
    except BuildError as e:
        print(f"ctrlgen build: {e}", file=sys.stderr)
        return 1
    print(module.__file__)
    return 0


if __name__ == "__main__":
    sys.exit(main())
