#!/usr/bin/env python3
"""The paper's substitution query (Alg. 1): the salad's plan needs a spoon to stir, the scene
has none; which scene object can stand in for it, and why are the others rejected?

    python3 substitution.py [--server HOST:PORT] [--missing spoon] [--scene a,b,c]
"""
import argparse
import sys

import roar

SALAD_SCENE = "cucumber,knife,board,bowl,bottle,table,hand"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", help="ROAR server (default $ROAR_SERVER or 127.0.0.1:50051)")
    parser.add_argument("--missing", default="spoon", help="the object the plan lacks")
    parser.add_argument("--scene", default=SALAD_SCENE, help="comma-separated scene objects")
    args = parser.parse_args()
    try:
        with roar.Client(args.server) as client:
            answer = client.substitutes(args.missing, scene=args.scene.split(","))
    except roar.RoarError as e:
        print(f"substitution: {e}", file=sys.stderr)
        return 1
    print(f"{args.missing} is missing; it must hold {', '.join(answer.required_predicates)}")
    for match in answer.substitutes:
        why = ", ".join(f"{e.predicate} {e.score:.2f} ({e.provenance.value})"
                        for e in match.evidence)
        print(f"  substitute {match.object:10} rank {match.rank:.3f}: {why}")
    for rejection in answer.rejected:
        print(f"  rejected   {rejection.object:10} lacks {', '.join(rejection.missing)}")
    if answer.unknown_scene_objects:
        print(f"  unknown to ROAR: {', '.join(answer.unknown_scene_objects)}")
    if answer.best is None:
        print(f"no substitute: no scene object holds {', '.join(answer.unmet_predicates)}")
        return 3
    print(f"plan: use the {answer.best} instead of the {args.missing}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
