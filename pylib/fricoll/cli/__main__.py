import sys

from fricoll.cli.main import main

sys.exit(main())
