#!/usr/bin/env bash
# pip install "$@" with every version from the lock, saying why when it fails. pip retries a broken
# connection with warnings and then ends on "no matching distribution found", so the real cause (a
# certificate refused, a host not found) is only in lines far above the end of the build's log:
# they are said again, last, with what to do about a refused certificate.
#   PIP_CONSTRAINT=/opt/facing/requirements-lock.txt bash docker/pip-install.sh .
set -uo pipefail
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
if python -m pip install --no-cache-dir --progress-bar off "$@" >"$log" 2>&1; then
  tail -n 3 "$log"
  exit 0
fi
cat "$log"
{
  echo
  echo "pip install failed. What it met on the way:"
  grep -E "Retrying|SSLError|CERTIFICATE|certificate|NewConnectionError|Name or service not known|ProxyError|Could not fetch" "$log" \
    | sed -E 's/^.*after connection broken by //' | sort -u | tail -n 5
  if grep -q -E "CERTIFICATE_VERIFY_FAILED|certificate verify failed" "$log"; then
    echo "A server's certificate was refused. Behind a proxy that re-signs HTTPS, give the build the host's CA bundle:"
    echo "  -v /etc/ssl/certs/ca-certificates.crt:/etc/ssl/certs/ca-certificates.crt:ro"
  fi
} >&2
exit 1
