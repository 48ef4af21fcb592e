"""Check that an equipage keeps the planner contract (harness.flight.contract), as the loop
builds it: the types of its decisions, determinism under a seed, the global random state left
alone, latency within the surveillance period, and what it does with no tracks, with 30
tracks and with a track at zero range. Exit 0 with a one-line summary; exit 2 naming the
first problem. NAME is a built-in, a plugin (`wellclear equipages`), a module reference
(package.module:Factory) or an equipage the --config file defines. `wellclear batch` runs the
same check before it flies anything not built in.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from harness.cli.common import add_config_flag, argument_error, check_seed, loop_config

if TYPE_CHECKING:
    from harness.flight.config import LoopConfig
    from harness.flight.contract import ContractReport

HELP = "check that an equipage (built-in, plugin or module:Factory) keeps the planner contract"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", metavar="NAME", help="the equipage")
    parser.add_argument("--seed", type=int, default=0, help="the check scenario's seed")
    add_config_flag(parser)


def main(args: argparse.Namespace) -> int:
    check_seed(args.seed)
    config = loop_config(args.config)
    report = check(args.name, config, args.seed, "NAME")
    print(f"wellclear check-equipage: {report.summary()}")
    return 0


def check(name: str, config: LoopConfig, seed: int, flag: str) -> ContractReport:
    """The contract report of `name`; InputError ("arguments: FLAG: NAME: problem") when it
    cannot be built or breaks the contract."""
    from harness.flight.contract import PlannerContractError, check_equipage
    from harness.flight.errors import FlightConfigError

    try:
        return check_equipage(name, config, seed=seed)
    except PlannerContractError as exc:
        raise argument_error(flag, f"{name}: {exc.problem}") from None
    except FlightConfigError as exc:
        problem = exc.problem if exc.problem.startswith(f"{name}:") else f"{name}: {exc.problem}"
        raise argument_error(flag, problem) from None
    except Exception as exc:  # noqa: BLE001 - building the planner failed: the plugin's problem
        raise argument_error(
            flag, f"{name}: building its planner raised {type(exc).__name__}: {exc}"
        ) from None
