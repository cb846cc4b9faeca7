"""
The ``recorder`` executable: record topics into an MCAP bag (``ros2 run auv_smc_ros recorder``).

Parameters of the node ``recorder``:

* ``topics`` (string array): topics to record, ``name`` or ``name:pkg/msg/Type``; empty
  records every topic.
* ``output`` (string): the ``.mcap`` file; empty gives ``rosbag2_<date>-<time>.mcap`` in the
  working directory.
* ``chunk_size`` (int, bytes), ``compression`` (``zstd``, ``lz4`` or ``none``),
  ``flush_period`` (float, wall-clock seconds between flushes; 0 after every message).

The file is finished (summary, footer) on SIGINT / Ctrl-C and on an external shutdown.

Exit status: 0 recorded and finished; 1 the bag cannot be created (one line on stderr, at
start-up, before any subscription) or writing it failed later (a full disk: one error line, the
recording stops, the file up to the last flush stays readable and the process exits).
"""

import argparse
import os
import sys
import time
from typing import List, Optional

__all__ = ['main']

DESCRIPTION = 'Record ROS 2 topics into an MCAP bag (rosbag2 ros2 profile).'
PARAMETERS = """ROS parameters (set with --ros-args -p name:=value):
  topics        string array: topics to record, name or name:pkg/msg/Type (default: all)
  output        string: the .mcap file (default: rosbag2_<date>-<time>.mcap)
  chunk_size    int: uncompressed chunk size in bytes (default: 786432)
  compression   string: zstd, lz4 or none (default: zstd)
  flush_period  float: wall-clock seconds between flushes to disk (default: 1.0)

example:
  ros2 run auv_smc_ros recorder --ros-args -p "topics:=[odom, wrench_cmd, plan]" \\
    -p output:=runs/demo.mcap
"""


def _parse_topic(entry: str):
    name, _, type_name = entry.partition(':')
    return (name.strip(), type_name.strip()) if type_name.strip() else name.strip()


def _build_parser() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(
        prog='ros2 run auv_smc_ros recorder', description=DESCRIPTION, epilog=PARAMETERS,
        formatter_class=argparse.RawDescriptionHelpFormatter)


def _make_node_class():
    # Imported here so that --help works without initialising (or importing) rclpy.
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.exceptions import ParameterUninitializedException
    from rclpy.node import Node
    from rclpy.task import Future
    from rclpy.parameter import Parameter

    from auv_smc_ros.bag.errors import BagError
    from auv_smc_ros.bag.recorder import Recorder
    from auv_smc_ros.bag.writer import DEFAULT_CHUNK_SIZE

    class RecorderNode(Node):
        """A node that records its parameter ``topics`` into the MCAP file ``output``."""

        def __init__(self) -> None:
            super().__init__('recorder')
            #: Done (with the error) when writing failed and recording stopped.
            self.failed = Future()
            self.declare_parameter('topics', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
                description='topics to record (name or name:pkg/msg/Type); empty: all'))
            self.declare_parameter('output', '', ParameterDescriptor(
                description='MCAP file to write; empty: rosbag2_<date>-<time>.mcap'))
            self.declare_parameter('chunk_size', DEFAULT_CHUNK_SIZE, ParameterDescriptor(
                description='uncompressed chunk size in bytes'))
            self.declare_parameter('compression', 'zstd', ParameterDescriptor(
                description='chunk compression: zstd, lz4 or none'))
            self.declare_parameter('flush_period', 1.0, ParameterDescriptor(
                description='wall-clock seconds between flushes to disk (0: every message)'))
            try:
                topics = [t for t in self.get_parameter('topics').value if t.strip()]
            except ParameterUninitializedException:
                topics = []
            output = self.get_parameter('output').value or time.strftime(
                'rosbag2_%Y_%m_%d-%H_%M_%S.mcap')
            self.recorder = Recorder(
                self, output, [_parse_topic(t) for t in topics],
                chunk_size=int(self.get_parameter('chunk_size').value),
                compression=str(self.get_parameter('compression').value),
                flush_period_s=float(self.get_parameter('flush_period').value),
                on_error=self.failed.set_result)
            self.get_logger().info(
                f'recording {", ".join(topics) if topics else "all topics"} '
                f'into {self.recorder.path}')

        def destroy_node(self) -> None:
            """Finish the bag file, then destroy the node (a write failure is kept)."""
            try:
                self.recorder.close()
            except BagError:
                pass   # kept in self.recorder.error, reported by main()
            counts = self.recorder.counts
            if self.recorder.error is None:
                self.get_logger().info(
                    f'wrote {sum(counts.values())} messages to {self.recorder.path}: {counts}')
            super().destroy_node()

    return RecorderNode


def main(args: Optional[List[str]] = None) -> int:
    """
    Run the recorder node until Ctrl-C or shutdown.

    Parameters
    ----------
    args : list of str, optional
        Command-line arguments without the program name (default ``sys.argv[1:]``); ROS
        arguments (``--ros-args ...``) are passed to rclpy.

    Returns
    -------
    int
        0 on success, 1 if the bag could not be created or written.

    """
    argv = sys.argv[1:] if args is None else list(args)
    from rclpy.utilities import remove_ros_args
    _build_parser().parse_args(remove_ros_args(['recorder'] + argv)[1:])
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from auv_smc_ros.bag.errors import BagError

    rclpy.init(args=['recorder'] + argv)
    node = None
    try:
        node = _make_node_class()()
        rclpy.spin_until_future_complete(node, node.failed)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except BagError as error:
        print(f'recorder: {error}', file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if node.recorder.error is not None:
        if not node.failed.done():  # the file could not be finished at shutdown
            print(f'recorder: {node.recorder.error}', file=sys.stderr)
        return 1   # a failure during the recording was logged once by the Recorder
    return 0


if __name__ == '__main__':
    sys.exit(main())
