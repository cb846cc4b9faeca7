"""What every executable of the package shares: argument handling and the spin loop."""

import argparse
import os
import sys
from typing import Callable, List, Optional

import rclpy
from rclpy.exceptions import (InvalidParameterTypeException,
                              InvalidParameterValueException)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.utilities import remove_ros_args


def ros_environment_defaults() -> None:
    """Keep DDS discovery on this machine unless the user chose otherwise."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def parse_help(name: str, description: str, args: Optional[List[str]]) -> List[str]:
    """
    Handle ``--help`` before rclpy starts; return the arguments for rclpy.

    Only ROS arguments (``--ros-args ...``) are accepted besides ``--help``.
    """
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(
        prog=f'ros2 run auv_smc_ros {name}', description=description,
        epilog='ROS arguments: --ros-args -p NAME:=VALUE --params-file FILE -r OLD:=NEW '
               '(parameters: ros2 param list / describe on the running node).')
    parser.parse_args(remove_ros_args(args=argv)[1:])
    return argv


def run_node(name: str, description: str, make_node: Callable[[], Node],
             args: Optional[List[str]] = None) -> int:
    """Spin one node in the demo_nodes_py style; return the exit status."""
    argv = parse_help(name, description, args)
    ros_environment_defaults()
    rclpy.init(args=argv)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, InvalidParameterTypeException, InvalidParameterValueException) as err:
        # Invalid parameters at start-up: one clear line, no traceback.
        print(f'{name}: error: {err}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
