import sys

from citf_cli.main import main

sys.exit(main())
