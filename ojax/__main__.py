import sys

from ojax.cli.main import main

sys.exit(main())
