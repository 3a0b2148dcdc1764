import sys

from facing.client.cli import main

sys.exit(main())
