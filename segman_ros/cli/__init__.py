"""The ``segman`` command. One verb per module (as in ros2cli); each module defines

    HELP = "one line"
    def add_arguments(parser: argparse.ArgumentParser) -> None
    def main(args: argparse.Namespace) -> int
"""
