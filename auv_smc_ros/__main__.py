"""``python -m auv_smc_ros``: see :mod:`auv_smc_ros.cli`."""

import sys

from auv_smc_ros.cli import main

sys.exit(main())
