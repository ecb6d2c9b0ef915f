import sys

from cablefx.cli import main

sys.exit(main())
