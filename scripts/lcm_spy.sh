#!/usr/bin/env bash
# lcm-spy showing EVB's traffic decoded: requests, replies, status and rollout messages.
#   scripts/lcm_spy.sh [LCM_URL]     (default: LCM_DEFAULT_URL, else the server's host-only default)
# Needs a display, a JRE and Debian's liblcm-java and libjchart2d-java, and the Java message types
# (build/java/evb_lcmtypes_java.jar, built when a JDK is present: default-jdk-headless). Debian's own
# lcm-spy script cannot be used: it passes -Xincgc, which Java 9 and later refuse, and fixes the class
# path, so lcm-spy would not see the types.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
jar=${EVB_BUILD_DIR:-$root/build}/java/evb_lcmtypes_java.jar
url=${1:-${LCM_DEFAULT_URL:-udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304}}
for f in /usr/share/java/lcm.jar /usr/share/java/jchart2d.jar; do
  [ -f "$f" ] || { echo "lcm_spy.sh: $f missing (apt-get install liblcm-java libjchart2d-java)" >&2; exit 2; }
done
[ -f "$jar" ] || { echo "lcm_spy.sh: $jar missing: build with a JDK installed (apt-get install default-jdk-headless, then scripts/build.sh)" >&2; exit 2; }
command -v java > /dev/null || { echo "lcm_spy.sh: no java on PATH (apt-get install default-jre)" >&2; exit 2; }
exec java -Djava.net.preferIPv4Stack=true -Xmx256m -cp "/usr/share/java/lcm.jar:/usr/share/java/jchart2d.jar:$jar" \
  lcm.spy.Spy --lcm-url="$url"
