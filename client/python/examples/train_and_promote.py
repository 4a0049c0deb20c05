#!/usr/bin/env python3
"""Training and promoting a model: starts a training job, follows it to the end, shows the
held-out metrics of the models, and makes the one with the best AUC the active one (the
server promotes a model only if it beats the active one and the base rate; this script
shows how an operator can overrule that, and roll back).

    python3 train_and_promote.py [--server HOST:PORT] [--learner ha|mmr] [--param k=v ...]
"""
import argparse
import sys

import roar


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", help="ROAR server (default $ROAR_SERVER or 127.0.0.1:50051)")
    parser.add_argument("--learner", default="ha", choices=["ha", "mmr"])
    parser.add_argument("--param", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--token", help="admin token (default $ROAR_TOKEN)")
    args = parser.parse_args()
    params = dict(p.split("=", 1) for p in args.param)
    try:
        with roar.Client(args.server, token=args.token) as client:
            job = client.learn.train(args.learner, params, wait=True)
            print(f"job {job.id} {job.state.value}"
                  + (f": model {job.model_version}" if job.model_version else "")
                  + (f" ({job.error})" if job.error else ""))
            models = client.learn.models()
            for m in models:
                metrics = ", ".join(f"{k} {v:.3f}" for k, v in sorted(m.metrics.items()))
                print(f"  model {m.version} {m.learner} {m.status}"
                      f"{' (active)' if m.active else ''}: {metrics}")
            usable = [m for m in models
                      if not m.predictions_pruned and "held_out_auc" in m.metrics]
            if not usable:
                print("no model to promote (too little evidence to judge one)")
                return 0
            best = max(usable, key=lambda m: m.metrics["held_out_auc"])
            if not best.active:
                best = client.learn.activate(best.version)
            print(f"model {best.version} ({best.learner}) is active")
    except roar.RoarError as e:
        print(f"train_and_promote: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
