"""``choirbot bag record`` and ``choirbot bag info``: rosbag2-compatible MCAP files,
written and summarised without a ROS install."""

from __future__ import annotations

import argparse
import time

from choirbot.errors import ChoirbotError

#: After the stop signal, the recorder takes queued messages until none came for this long.
DRAIN_QUIET_SEC = 0.5


def bag_record(args: argparse.Namespace) -> int:
    """Record until Ctrl-C or SIGTERM, then take what is still queued (a recorder may
    run behind a fast run) and close the file with its summary and index."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from choirbot.ros.bag import BagRecorder
    from choirbot.ros.spin import init_with_stop_signals

    if not args.all and not args.topics:
        raise ChoirbotError("give the topics to record, or -a for all of them")
    stop = init_with_stop_signals()
    recorder = BagRecorder(args.output, [] if args.all else args.topics, use_sim_time=args.use_sim_time)
    executor = SingleThreadedExecutor()
    executor.add_node(recorder)
    try:
        while not stop:
            executor.spin_once(timeout_sec=0.1)
        quiet_since = time.monotonic()
        while time.monotonic() - quiet_since < DRAIN_QUIET_SEC and len(stop) < 2:  # a second signal: now
            taken = sum(recorder.counts.values())
            executor.spin_once(timeout_sec=0.05)
            if sum(recorder.counts.values()) != taken:
                quiet_since = time.monotonic()
    finally:
        recorder.close()
        executor.shutdown(timeout_sec=0)
        recorder.destroy_node()
        rclpy.try_shutdown()
    print(f"recorded {sum(recorder.counts.values())} messages on {len(recorder.counts)} topics to {args.output}")
    return 0


def bag_info(args: argparse.Namespace) -> int:
    from choirbot.ros.bag import bag_summary

    info = bag_summary(args.bag_file)
    print(f"Files:             {args.bag_file}\nStorage id:        mcap\nDuration:          {info['duration_s']:.3f}s")
    print(f"Messages:          {info['messages']}\nTopic information:")
    for topic, t in info["topics"].items():
        print(f"  Topic: {topic} | Type: {t['type']} | Count: {t['count']} | Serialization Format: cdr")
    return 0
