import sys

from mirosot.cli import main

sys.exit(main())
