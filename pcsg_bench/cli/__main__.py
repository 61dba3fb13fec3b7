"""``python -m pcsg_bench.cli``: the ``pcsg-bench`` command."""

import sys

from pcsg_bench.cli import main

sys.exit(main())
