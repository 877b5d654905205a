"""``python -m ltlcert``: the ``ltlcert`` command."""

import sys

from ltlcert.cli import main

sys.exit(main())
