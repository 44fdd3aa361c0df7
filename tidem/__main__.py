import sys

from tidem.cli import main

sys.exit(main())
