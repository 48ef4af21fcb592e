"""List the equipages `--equipage` can name: the built-ins, then the plugins installed (entry
points of the group "wellclear.equipages"), each with its source: built in, or the
distribution and version holding it and its entry point. A plugin that cannot be loaded is
listed with the reason. A module reference (`--equipage package.module:Factory`) needs no
registration and is not listed. docs/equipages.md says how to write a plugin.
"""

from __future__ import annotations

import argparse

HELP = "list the equipages (built-in and plugins) and where each comes from"


def configure(parser: argparse.ArgumentParser) -> None:
    del parser  # no options


def main(args: argparse.Namespace) -> int:
    del args
    from harness.equipages import registry

    entries = registry()
    width = max(len(name) for _, name, _ in entries)
    print("equipages (--equipage NAME):")
    for spec, name, problem in entries:
        if spec is None:
            print(f"  {name:<{width}}  cannot be loaded: {problem}")
        else:
            print(f"  {name:<{width}}  {spec.source.describe()}: {spec.title}")
    return 0
