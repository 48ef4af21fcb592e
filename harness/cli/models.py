"""List the encounter models shipped and the MIT LL parameter files they can read.

A model's name is what `wellclear batch --model NAME` and `wellclear sample --model NAME` take;
each is a settings file under encounters/models/, which a copy can change and pass as
`--model FILE.toml` (its `kind` selects the model: random, or mitll for an MIT LL parameter
file). The parameter files listed after the models ship with wellclear (their BSD 2-Clause
LICENSE and distribution statement beside them); a mitll settings file names one as
`parameter_file`, or a path to another.
"""

from __future__ import annotations

import argparse

from encounters.random_model import MODELS_DIR, shipped_models

HELP = "list the encounter models shipped (the names --model takes) and the MIT LL files"


def configure(parser: argparse.ArgumentParser) -> None:
    del parser  # no options


def main(args: argparse.Namespace) -> int:
    from encounters.mitll import vendored_descriptions, vendored_models

    del args
    models = shipped_models()
    width = max(len(name) for name, _, _ in models)
    print(f"encounter models ({MODELS_DIR}):")
    for name, kind, description in models:
        print(f"  {name:<{width}}  {kind:<6}  {description}")
    files = vendored_models()
    about = vendored_descriptions()
    width = max(len(f) for f in files)
    print("MIT LL parameter files shipped (a mitll model's parameter_file):")
    for f in files:
        print(f"  {f:<{width}}  {about.get(f, '')}")
    return 0
