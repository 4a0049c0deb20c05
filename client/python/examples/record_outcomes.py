#!/usr/bin/env python3
"""Recording execution outcomes: after the robot stirred with a substitute, it tells ROAR
how that went (source `execution`), and ROAR's confidence in the fact follows the evidence.
The request id makes the write safe to retry: a robot that lost the reply and sends the
same outcome again stores it once.

    python3 record_outcomes.py [--server HOST:PORT] [--object knife] [--action stir]
                               [--role with] [--score 1] [--times 3]
"""
import argparse
import sys

import roar


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", help="ROAR server (default $ROAR_SERVER or 127.0.0.1:50051)")
    parser.add_argument("--object", default="knife")
    parser.add_argument("--action", default="stir")
    parser.add_argument("--role", default="with")
    parser.add_argument("--score", type=float, default=1.0, help="1: it worked, 0: it failed")
    parser.add_argument("--times", type=int, default=3, help="executions to record")
    args = parser.parse_args()
    try:
        with roar.Client(args.server) as client:
            before = client.score(args.object, args.action, args.role)
            print(f"before: {before.predicate or args.action} {before.score:.2f}, confidence "
                  f"{before.confidence:.2f} ({before.provenance.value})")
            for i in range(args.times):
                outcome = roar.Observation(args.object, args.action, args.role, args.score,
                                           author="robot-arm-1")
                stored = client.observe(outcome, source=roar.Source.EXECUTION)
                # A retry with the same request id is a replay, not a second observation.
                replay = client.observe(outcome, source=roar.Source.EXECUTION,
                                        request_id=stored.request_id)
                key = stored.keys[0]
                print(f"execution {i + 1}: stored as {key.site}/{key.id}"
                      f" (retry replayed: {replay.replayed})")
            after = client.score(args.object, args.action, args.role)
            sources = after.evidence.sources if after.evidence else {}
            print(f"after:  {after.predicate or args.action} {after.score:.2f}, confidence "
                  f"{after.confidence:.2f} ({after.provenance.value}; evidence {sources})")
    except roar.RoarError as e:
        print(f"record_outcomes: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
