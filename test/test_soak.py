"""
A shortened soak run (10 min of simulated time at 100 Hz, lockstep, recording).

The full hour is ``python -m auv_smc_ros soak --duration 3600`` (README, "Faults and bad
input"). Here: every message published on a recorded topic is in the bag, and the resident
memory at the end is within :data:`RSS_BOUND_MB` of the value after the first simulated minute.
"""

import os

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # conftest sets these too
os.environ.setdefault('ROS_DOMAIN_ID', str(61 + os.getpid() % 40))

from auv_smc_ros.bag.reader import bag_info  # noqa: E402
from auv_smc_ros.cli import main as cli_main  # noqa: E402
from auv_smc_ros.soak import format_result, rss_kib, run_soak  # noqa: E402

DURATION_S = 600.0
#: Accepted RSS growth from the first simulated minute to the end [MiB].
RSS_BOUND_MB = 3.0


def test_ten_minutes_lose_nothing_and_keep_memory_flat(tmp_path):
    bag = tmp_path / 'soak.mcap'
    result = run_soak(DURATION_S, bag=str(bag), rss_tolerance_mb=RSS_BOUND_MB)
    print(format_result(result))
    assert result.steps == int(DURATION_S * 100)
    assert result.missing == {}
    info = bag_info(bag)
    for topic in ('/odom', '/wrench_cmd', '/plan', '/diagnostics'):
        assert info.counts[topic] == result.published[topic] > 0, topic
    assert info.counts['/odom'] >= result.steps
    assert result.rss_growth_mb <= RSS_BOUND_MB, result.rss_samples
    assert result.ok


def test_rss_reads_proc_status():
    before = rss_kib()
    ballast = bytearray(32 * 1024 * 1024)
    ballast[::4096] = b'\x01' * len(ballast[::4096])   # touch every page
    assert rss_kib() - before > 30 * 1024
    del ballast


def test_soak_command_refuses_a_duration_within_the_warmup(capsys):
    assert cli_main(['soak', '--duration', '30']) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'warm-up' in err
