"""``python -m auv_sync_ros`` is the ``auv-sync`` command."""

import sys

from auv_sync_ros.cli import main

sys.exit(main())
