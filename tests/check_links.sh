#!/usr/bin/env bash
# Fails when any of the given programs links PCL, OpenCV or OctoMap (by ldd): the `semmap` CLI
# replays recordings with the recording module's own codecs and talks to the server through the
# client library, neither of which needs the pipeline's libraries.
# Usage: check_links.sh PROGRAM...
set -euo pipefail
status=0
for program in "$@"; do
  if ! libs=$(ldd "$program"); then
    echo "FAIL: ldd cannot read $program" >&2
    status=1
  elif grep -Ei 'libpcl|libopencv|liboctomap|liboctomath|libvtk' <<<"$libs"; then
    echo "FAIL: $program links the libraries above" >&2
    status=1
  else
    echo "ok: $program links $(wc -l <<<"$libs") libraries, none of PCL, OpenCV or OctoMap"
  fi
done
exit $status
