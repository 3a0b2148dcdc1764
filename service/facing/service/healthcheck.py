"""``python -m facing.service.healthcheck``: exit 0 when the local server answers /readyz with 200.

Container HEALTHCHECKs call it, so the port comes from the same settings as the server's.
"""

from __future__ import annotations

import sys
import urllib.error
import urllib.request

from facing.service.config.settings import Settings


def main() -> int:
    port = Settings().server.port
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/readyz", timeout=2) as response:
            return 0 if response.status == 200 else 1
    except (urllib.error.URLError, OSError):
        return 1


if __name__ == "__main__":
    sys.exit(main())
