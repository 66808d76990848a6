"""Entry point of the ``segman`` console script: dispatches to ``segman_ros.cli.<verb>``."""
from __future__ import annotations

import argparse
import importlib
import sys

# Verb -> module; modules import lazily so ``segman plan`` never loads rclpy.
VERBS = {
    "plan": "segman_ros.cli.plan",
    "bench": "segman_ros.cli.bench",
    "call": "segman_ros.cli.call",
    "scene": "segman_ros.cli.scene",
    "replay": "segman_ros.cli.replay",
    "stress": "segman_ros.cli.stress",
    "generate": "segman_ros.cli.generate",
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="segman", description="SeGMan manipulation planner tools.")
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    available = {}
    for verb, module_name in VERBS.items():
        if verb in argv[:1] or not argv or argv[0] in ("-h", "--help"):
            try:
                module = importlib.import_module(module_name)
            except ModuleNotFoundError as exc:
                if exc.name != module_name:
                    raise
                continue
            available[verb] = module
            module.add_arguments(sub.add_parser(verb, help=module.HELP, description=module.HELP))
        else:
            sub.add_parser(verb)
    args = parser.parse_args(argv)
    if args.verb is None:
        parser.print_help()
        return 2
    if args.verb not in available:
        parser.error(f"verb '{args.verb}' is not available in this install")
    return int(available[args.verb].main(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
