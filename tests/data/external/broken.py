"""An external planner that speaks the protocol, then breaks at its third update, as its
first argument says:

crash   exits with status 3 after a traceback on stderr;
hang    stops answering; it ignores SIGTERM and its stdin's EOF throughout (only SIGKILL
        ends it);
garbage answers a line that is not JSON;
schema  answers JSON of the wrong shape (waypoints as a string);
slow    answers correctly, but 3 s late;
signal  kills itself with SIGSEGV.

Before breaking it writes "broken planner: MODE at update 3" to stderr, which the harness's
error must quote.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time

MODE = sys.argv[1]


def answer(msg: dict[str, object], **fields: object) -> None:
    sys.stdout.write(json.dumps({"type": msg["type"], "seq": msg["seq"], **fields}) + "\n")
    sys.stdout.flush()


def main() -> None:
    if MODE == "hang":
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    updates = 0
    for line in sys.stdin:
        msg = json.loads(line)
        if msg["type"] == "hello":
            answer(msg, protocol=1)
            continue
        if msg["type"] == "reset":
            answer(msg)
            continue
        updates += 1
        if updates == 3:
            print(f"broken planner: {MODE} at update 3", file=sys.stderr, flush=True)
            if MODE == "crash":
                raise RuntimeError("the logic fell over")
            if MODE == "hang":
                break
            if MODE == "garbage":
                sys.stdout.write("this is not json\n")
                sys.stdout.flush()
                continue
            if MODE == "schema":
                sys.stdout.write(
                    json.dumps(
                        {"type": "decision", "seq": msg["seq"], "waypoints_ned": "turn left"}
                    )
                    + "\n"
                )
                sys.stdout.flush()
                continue
            if MODE == "slow":
                time.sleep(3.0)
            if MODE == "signal":
                os.kill(os.getpid(), signal.SIGSEGV)
        answer({"type": "decision", "seq": msg["seq"]}, waypoints_ned=None, threat_ids=[])
    while MODE == "hang":  # at update 3, or at EOF
        time.sleep(60)


if __name__ == "__main__":
    try:
        main()
    except RuntimeError:
        import traceback

        traceback.print_exc()
        sys.exit(3)
