"""``python -m mjflex``: the ``mjflex`` command (:func:`mjflex.cli.main`)."""

import sys

from mjflex.cli import main

sys.exit(main())
