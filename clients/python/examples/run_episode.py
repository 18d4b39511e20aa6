"""Runs one BILBO episode on a running stack and prints its events.

    bilboctl up &                       # a simulated stack (or the real one)
    python examples/run_episode.py --bag A --state hard --mode bilbo --method opt

Ctrl-C aborts the episode (both arms stop together). Exit 0 when it succeeded, 1 otherwise.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from bilbo_client import Client  # noqa: E402


def show(event):
    line = "{:>4} {:<18} {}".format(event.seq, event.kind, event.text)
    m = event.metrics
    if m is not None:
        line += "  [area {} volume {} elongation {}]".format(
            m.area_ratio, m.volume_ratio, m.elongation)  # None when undefined
    print(line, flush=True)


def main():
    p = argparse.ArgumentParser(description="Run one BILBO episode.")
    p.add_argument("--domain", help="iceoryx2 domain (bilboctl --domain); default: iceoryx2's")
    p.add_argument("--prefix", default="bilbo", help="service prefix (bilboctl --prefix)")
    p.add_argument("--bag", default="A")
    p.add_argument("--state", default="hard", choices=["easy", "hard"])
    p.add_argument("--mode", default="bilbo", choices=["bilbo", "dynamic-only", "refine-only"])
    p.add_argument("--method", default="opt", choices=["opt", "tau", "tc"])
    args = p.parse_args()

    with Client(domain=args.domain, prefix=args.prefix) as bilbo:
        status = bilbo.status()
        print("bilbo-control pid {}: arms {}".format(
            status.pid, ", ".join(a.mode for a in status.arms)))
        reply = bilbo.start_episode(args.bag, args.state, args.mode, args.method)
        print(reply.text)
        try:
            end = bilbo.wait_for_end(reply.episode_id, on_event=show)
        except KeyboardInterrupt:
            print(bilbo.abort().text)
            end = bilbo.wait_for_end(reply.episode_id, timeout=30, on_event=show)
        latest = bilbo.latest_metrics()
        if latest is not None:
            print("now: area ratio {}, volume ratio {}, open {}".format(
                latest.area_ratio, latest.volume_ratio, latest.open))
        print("episode {} {}".format(reply.episode_id, end.outcome))
        return 0 if end.outcome == "succeeded" else 1


if __name__ == "__main__":
    sys.exit(main())
