#!/bin/bash
# coldcmp.sh ROUNDS name=SRC_DIR ... : a first (cold: empty numba and sdpkit caches) sdp wordlength
# of each source tree, interleaved; prints "name wall user sys" (session 7)
R=$1; shift
for i in $(seq 1 $R); do for t in "$@"; do n=${t%%=*}; p=${t#*=}; d=$(mktemp -d)
  r=$( { /usr/bin/time -f "%e %U %S" env PYTHONPATH=$p NUMBA_CACHE_DIR=$d/n SDPKIT_CACHE_DIR=$d/s python3 -m sdpkit.cli wordlength "$(git rev-parse --show-toplevel)/examples/short_period.toml" --quiet >/dev/null; } 2>&1 | tail -1)
  echo "$n $r"; rm -rf $d; done; done
