"""`python -m phongcast.cli`, as the `phongcast` command."""

import sys

from . import main

sys.exit(main())
