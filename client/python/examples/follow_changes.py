#!/usr/bin/env python3
"""Following changes live: prints every change of ROAR's knowledge as it happens (new
evidence per object, promoted models, predicate definitions), and resumes after a lost
connection from the last revision it saw, so that nothing is missed.

    python3 follow_changes.py [--server HOST:PORT] [--count N]
"""
import argparse
import sys
import time

import roar


def describe(change: roar.Change) -> str:
    if change.kind is roar.ChangeKind.HELLO:
        return f"watching from revision {change.revision}"
    if change.kind is roar.ChangeKind.FACTS:
        predicates = ", ".join(a.predicate or f"{a.action}/{a.role}" for a in change.affordances)
        return f"facts {change.object}: {predicates}"
    if change.kind is roar.ChangeKind.MODEL:
        return f"model {change.model_version} is active"
    return f"{change.kind.value} {change.object}".rstrip()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", help="ROAR server (default $ROAR_SERVER or 127.0.0.1:50051)")
    parser.add_argument("--count", type=int, default=0,
                        help="stop after N changes (not counting the hello; 0: never)")
    args = parser.parse_args()
    seen, revision, instance = 0, None, ""
    with roar.Client(args.server) as client:
        while True:
            try:
                with client.watch(from_revision=revision, server_instance=instance) as changes:
                    for change in changes:
                        print(f"[{change.revision}] {describe(change)}", flush=True)
                        revision, instance = change.revision, change.server_instance
                        if change.kind is not roar.ChangeKind.HELLO:
                            seen += 1
                            if args.count and seen >= args.count:
                                return 0
            except roar.Unavailable as e:
                print(f"connection lost ({e.message}); resuming", file=sys.stderr)
                time.sleep(1)
            except roar.OutOfRange:
                # Another server instance (a restart): its revisions start anew.
                print("server restarted; following from now on", file=sys.stderr)
                revision, instance = None, ""


if __name__ == "__main__":
    sys.exit(main())
