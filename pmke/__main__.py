import sys

from pmke.cli.main import main

sys.exit(main())
