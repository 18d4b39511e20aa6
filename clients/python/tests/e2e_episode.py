"""End-to-end: the Python client against a real, simulated bilbo stack.

Run by ``tests/harness/tests/python_client.rs``, which starts the processes (both simulated
arms, bilbo-control, bilbo-planner, bilbo-perception, the simulated bag) in a private iceoryx2
domain, runs this script with ``$BILBO_PYTHON`` and compares what it prints with what its own
Rust subscribers received. By hand, against a stack from ``bilboctl up --domain D``::

    python tests/e2e_episode.py --domain D

It reads the status blackboard, has a start for an unknown bag refused, starts an episode on
bag A (hard, bilbo, opt), follows its events and the bag metrics until the first action's
motion has started, aborts, and waits for ``episode_aborted``. It checks what it can on its own
(exit 1 with the reason otherwise) and prints one tab-separated line per fact:

- ``status  pid  left-mode  right-mode``
- ``rejected  text`` / ``started  episode_id  text`` / ``aborted  episode_id  phase  actions``
- ``done  events  metrics-frames  last-fault-or--``
- ``event  seq  kind  stage  episode_id  action_index  metrics-frame-or--  text``
- ``metrics  frame  t_ns  <10 metrics, repr or None>  open  refine  <8 counts>  status-flags``
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from bilbo_client import Client, wire  # noqa: E402


class Failed(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Failed(what)


def escape(s):
    return s.replace("\\", "\\\\").replace("\t", "\\t").replace("\n", "\\n")


def out(*fields):
    print("\t".join(str(f) for f in fields), flush=True)


def metrics_line(m):
    values = [repr(getattr(m, f)) for f in wire.METRIC_FIELDS]
    counts = [getattr(m, f) for f in wire.COUNT_FIELDS]
    out("metrics", m.frame_number, m.t_ns, *values, m.open, m.refine, *counts,
        ",".join(m.status) or "-")


def event_line(e):
    frame = e.metrics.frame_number if e.metrics is not None else "-"
    out("event", e.seq, e.kind, e.stage, e.episode_id, e.action_index, frame, escape(e.text))


def run(args):
    with Client(domain=args.domain, prefix=args.prefix, open_timeout=30.0) as bilbo:
        st = bilbo.status()
        check(st.pid > 0, "the status report names the daemon's pid")
        check(all(a.mode == "holding" for a in st.arms), "both arms hold: {}".format(st.arms))
        out("status", st.pid, st.arms[0].mode, st.arms[1].mode)

        refused = bilbo.start_episode("Q", "hard", "bilbo", "opt", check=False)
        check(not refused.accepted, "bag Q is refused")
        check("unknown bag" in refused.text, "the refusal says why: " + refused.text)
        out("rejected", escape(refused.text))

        reply = bilbo.start_episode("A", "hard", "bilbo", "opt")
        episode = reply.episode_id
        check(episode >= 1 and reply.phase == "running", "started: {}".format(reply))
        out("started", episode, escape(reply.text))

        frames = []
        seen = []

        def take_metrics():
            for m in bilbo.poll_metrics():
                check(not frames or m.frame_number > frames[-1],
                      "metrics frames increase ({} after {})".format(m.frame_number, frames[-1:]))
                frames.append(m.frame_number)
                metrics_line(m)

        deadline = time.monotonic() + args.timeout
        moving = False
        while not moving:
            check(time.monotonic() < deadline,
                  "no action_started within {} s; events: {}".format(args.timeout, seen))
            take_metrics()
            for e in bilbo.poll_events():
                if e.episode_id != episode:
                    continue
                check(not seen or e.seq > seen[-1].seq, "event seqs increase")
                seen.append(e)
                event_line(e)
                check(not e.ends_episode, "the episode ended early: " + e.text)
                moving = e.kind == "action_started"
            time.sleep(0.01)
        kinds = [e.kind for e in seen]
        check(kinds[0] == "episode_started", "the episode's first event: {}".format(kinds))
        measured = [e for e in seen if e.kind == "metrics_measured"]
        check(measured and measured[0].metrics is not None,
              "settled metrics were measured before the first action: {}".format(kinds))
        check("action_planned" in kinds, "the action was planned: {}".format(kinds))

        before_abort = bilbo.status().seq
        abort = bilbo.abort()
        check(abort.accepted, "the abort is accepted")

        def on_event(e):
            seen.append(e)
            event_line(e)
            take_metrics()

        end = bilbo.wait_for_end(episode, timeout=args.timeout, on_event=on_event)
        check(end.outcome == "aborted", "the episode ends aborted: {}".format(end))
        take_metrics()
        check(frames, "bag metrics were received")
        after = bilbo.episode_status()
        check((after.phase, after.episode_id) == ("aborted", episode),
              "episode status after the abort: {}".format(after))
        out("aborted", episode, after.phase, after.actions_done)

        # Both arms come to rest together and hold again (in a report written after the abort).
        while True:
            st = bilbo.status()
            if st.seq > before_abort and all(a.mode == "holding" for a in st.arms):
                break
            check(time.monotonic() < deadline, "the arms hold again after the abort: {}".format(
                [a.mode for a in st.arms]))
            time.sleep(0.05)
        # A fault latched meanwhile (on a starved host a simulated arm may report a lost
        # packet during the stop) is the stack's business, not the client's: reported only.
        out("done", len(seen), len(frames), escape(st.last_fault or "-"))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--domain", default=None, help="iceoryx2 domain (bilboctl --domain)")
    p.add_argument("--prefix", default="bilbo", help="service prefix (bilboctl --prefix)")
    p.add_argument("--timeout", type=float, default=600.0,
                   help="watchdog for each wait, s (not a performance bound)")
    args = p.parse_args()
    try:
        run(args)
    except Failed as e:
        print("e2e_episode: FAILED: {}".format(e), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
