#!/usr/bin/env bash
# Opens lcm-spy decoding every deformservo channel.
#   tools/lcm-spy.sh [--lcm-url=URL]       (default: udpm://239.255.76.67:7667?ttl=0)
# Debian's lcm-spy wrapper fails on JDK 17 (-Xincgc) and ignores CLASSPATH, so this runs
# lcm.spy.Spy itself with lcm.jar, jchart2d and the generated types jar of the build tree
# (DEFORMSERVO_BUILD, default build/; built here if missing).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${DEFORMSERVO_BUILD:-$root/build}
types_jar=$build/lcmtypes/deformservo_lcmtypes.jar
if [[ ! -f $types_jar ]]; then
  [[ -f $build/CMakeCache.txt ]] || cmake -S "$root" -B "$build" >/dev/null
  cmake --build "$build" --target deformservo_lcmtypes_jar >/dev/null
fi
for jar in /usr/share/java/lcm.jar /usr/share/java/jchart2d.jar "$types_jar"; do
  [[ -f $jar ]] || { echo "lcm-spy.sh: $jar missing (run tools/install-deps.sh)" >&2; exit 1; }
done
url_given=0
for a in "$@"; do [[ $a == --lcm-url=* || $a == -l ]] && url_given=1; done
args=("$@")
((url_given)) || args=(--lcm-url="${LCM_DEFAULT_URL:-udpm://239.255.76.67:7667?ttl=0}" "${args[@]}")
exec java -Djava.net.preferIPv4Stack=true -Xmx256m \
  -cp "/usr/share/java/lcm.jar:/usr/share/java/jchart2d.jar:$types_jar" lcm.spy.Spy "${args[@]}"
