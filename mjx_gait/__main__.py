"""``python -m mjx_gait``: the ``mjx-gait`` command (:mod:`mjx_gait.cli`)."""

import sys

from mjx_gait.cli import main

if __name__ == "__main__":
    sys.exit(main())
