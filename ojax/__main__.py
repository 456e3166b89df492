import sys

from ojax.cli import main

sys.exit(main())
