#!/usr/bin/env bash
# The whole pipeline on this machine, end to end:
#   set up (scripts/setup.sh) and build if needed, fit the bundled 2-D demonstration with
#   `aldmp fit`, start aldmpd with a simulated robot in the loop (aldmp_sim_robot) in a private
#   network namespace over udpm, command a motion with `aldmp send` (start from where the robot
#   stands, a goal change mid-motion, a pause and a resume; the robot is held for 0.5 s, which
#   phase stopping absorbs), record everything with lcm-logger, and draw the demonstration
#   against the executed setpoints and the measured robot (PNG);
#   then the same beside a robot driver with physics: aldmpd --driver iiwa on drake-iiwa-driver's
#   protocol and clock against aldmp_sim_arm (PyBullet's KUKA iiwa), the 7-joint data/arm7.csv
#   with a goal change, a pause and a push on the arm that phase stopping absorbs by its external
#   torque; a picture of commanded and measured joints, tracking error, external torque, the
#   phase-stopping factor, and a rendered frame of the arm.
#
#   scripts/demo.sh [OUT_DIR]          (default: out/demo/)
#   env ALDMP_BUILD=build/release      the build folder (configured and built if incomplete)
#
# udpm stays inside the namespace (its own loopback): nothing is sent on this host's network.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=$(realpath -m "${ALDMP_BUILD:-$here/build/release}")
out=$(realpath -m "${1:-$here/out/demo}")
url="udpm://239.255.76.67:7667?ttl=0"

if [ -z "${ALDMP_DEMO_IN_NETNS:-}" ]; then
  cd "$here"
  if [ ! -x .venv/bin/python ]; then bash scripts/setup.sh; fi
  if [ ! -x "$build/daemon/aldmpd" ] || [ ! -x "$build/tools/aldmp" ] ||
     [ ! -x "$build/daemon/aldmp_sim_robot" ] || [ ! -f "$build/lcmtypes/aldmp/lcmt_robot_state.py" ]; then
    echo "demo: building in $build"
    bash scripts/configure.sh "$build"   # as scripts/test.sh does: they share build/release
    cmake --build "$build" -j "$(nproc)" --target aldmpd aldmp_cli aldmp_sim_robot aldmp_lcmtypes_python
  fi
  mkdir -p "$out"
  # Fixed scaling: the demo shows the start translated to where the robot stands and the goal
  # shaped (docs/daemon.md), within limits derived from the demonstrated motion; the default
  # similarity scaling would turn and scale the shape onto the robot's start-to-goal vector
  # (docs/design.md, "Spatial scaling"), which those tight limits need not allow.
  "$build/tools/aldmp" fit data/curve2d.csv -o "$out/curve2d.yaml" --scaling fixed
  "$build/tools/aldmp" fit data/arm7.csv -o "$out/arm7.yaml" --scaling fixed
  # A private network namespace: as root directly, otherwise inside a user namespace.
  if [ "$(id -u)" -eq 0 ]; then ns=(unshare --net); else ns=(unshare --user --map-root-user --net); fi
  ALDMP_DEMO_IN_NETNS=1 exec "${ns[@]}" "$0" "$out"
fi

ip link set lo up
ip route add 224.0.0.0/4 dev lo
aldmp="$build/tools/aldmp"
lcm_bin=$("$here/.venv/bin/python" -c 'import lcm,os;print(os.path.dirname(os.path.dirname(lcm.__file__)))')/bin

rm -f "$out/demo.lcm"
"$lcm_bin/lcm-logger" --quiet --lcm-url="$url" "$out/demo.lcm" &
logger=$!
"$build/daemon/aldmpd" --config "$here/config/sim_robot.yaml" --primitive "$out/curve2d.yaml" \
  --lcm-url "$url" 2>"$out/aldmpd.log" &
daemon=$!
trap 'kill -TERM $daemon $logger $robot 2>/dev/null || true' EXIT
"$aldmp" echo --lcm-url "$url" --channel ALDMP_STATUS --count 1 --timeout 10 >/dev/null
sed 's/^/  /' "$out/aldmpd.log"
# The robot stands 0.38 away from the demonstration's start (aldmpd publishes nothing until it
# reports, then holds there); 1.5 s into the motion it is held for 0.5 s.
echo "  aldmp_sim_robot --initial 0.25,-0.15 --lag 0.01 --hold-at 1.5 --hold-for 0.5"
"$build/daemon/aldmp_sim_robot" --lcm-url "$url" --initial 0.25,-0.15 --lag 0.01 \
  --hold-at 1.5 --hold-for 0.5 2>"$out/sim_robot.log" &
robot=$!
for _ in $(seq 50); do
  "$aldmp" echo --lcm-url "$url" --channel ALDMP_STATUS --count 1 --timeout 2 |
    grep -q '"robot_state_fresh":true' && break
  sleep 0.1
done

send() { echo "  aldmp send $*"; "$aldmp" send --lcm-url "$url" "$@" | sed 's/^/    /'; }
# finish STATUS_FILE DAEMON_LOG: until the motion has finished (state "finished" in the status;
# at most 15 s), the last status kept, then everything stopped (SIGTERM, the logger SIGINT).
finish() {
  for _ in $(seq 150); do
    if "$aldmp" echo --lcm-url "$url" --channel ALDMP_STATUS --count 1 --timeout 2 |
       grep -q '"state":"finished"'; then
      break
    fi
    sleep 0.1
  done
  sleep 0.3
  "$aldmp" echo --lcm-url "$url" --channel ALDMP_STATUS --count 1 >"$out/$1"
  kill -TERM $daemon
  wait $daemon
  kill -TERM $robot
  wait $robot || true
  kill -INT $logger
  wait $logger || true
  trap - EXIT
  tail -3 "$out/$2" | sed 's/^/  /'
}
send start curve2d
sleep 0.4
send goal --goal=-0.3,-0.45  # the goal moves mid-motion (demonstrated goal: -0.4,-0.3)
sleep 0.3
send pause
sleep 0.6
send resume
finish status.json aldmpd.log

PYTHONPATH="$build/lcmtypes" "$here/.venv/bin/python" "$here/daemon/scripts/plot_run.py" \
  "$out/demo.lcm" "$here/data/curve2d.csv" "$out/demo.png"
echo "demo: log $out/demo.lcm, plot $out/demo.png"

# Beside a robot driver with physics: aldmp_sim_arm speaks drake-iiwa-driver's protocol
# (IIWA_STATUS at 5 ms, IIWA_COMMAND), aldmpd --driver iiwa ticks once per status.
echo "demo: aldmpd --driver iiwa beside aldmp_sim_arm (PyBullet's iiwa)"
rm -f "$out/arm.lcm"
"$lcm_bin/lcm-logger" --quiet --lcm-url="$url" "$out/arm.lcm" &
logger=$!
"$build/daemon/aldmpd" --config "$here/config/sim_arm.yaml" --primitive "$out/arm7.yaml" \
  --lcm-url "$url" 2>"$out/aldmpd_arm.log" &
daemon=$!
trap 'kill -TERM $daemon $logger $robot 2>/dev/null || true' EXIT
"$aldmp" echo --lcm-url "$url" --channel ALDMP_STATUS --count 1 --timeout 10 >/dev/null
start=$(sed -n 3p "$here/data/arm7.csv" | cut -d, -f2-)
# At arm7's first pose; 2.2 s after the first command (about 1.3 s into the motion) 60 N press
# down on the end effector for 0.6 s.
echo "  aldmp_sim_arm --initial $start --push-at 2.2 --push-for 0.6 --push-force 0,0,-60"
PYTHONPATH="$build/lcmtypes" "$here/.venv/bin/python" "$here/tools/sim_arm/aldmp_sim_arm.py" \
  --lcm-url "$url" --initial "$start" --push-at 2.2 --push-for 0.6 --push-force 0,0,-60 \
  --render "$out/arm_frame.png" 2>"$out/sim_arm.log" &
robot=$!
# Until aldmpd holds the arm (its first status, then the iiwa's start-up guard): PyBullet takes
# a few seconds to start on a busy machine.
ready=0
for _ in $(seq 300); do
  if "$aldmp" echo --lcm-url "$url" --channel ALDMP_STATUS --count 1 --timeout 2 |
     grep -q '"state":"idle"'; then
    ready=1
    break
  fi
  if ! kill -0 $robot 2>/dev/null; then break; fi
  sleep 0.1
done
if [ $ready -eq 0 ]; then
  echo "demo: aldmpd did not get the simulated arm's statuses; aldmp_sim_arm said:" >&2
  sed 's/^/  /' "$out/sim_arm.log" >&2
  exit 1
fi
sleep 0.5
send start arm7
sleep 0.5
send goal --goal=1.0,-0.2,-0.2,-1.0,-0.5,1.1,1.8  # demonstrated goal: 0.9,-0.1,-0.2,-1,-0.5,1.1,1.8
sleep 0.3
send pause
sleep 0.4
send resume
finish status_arm.json aldmpd_arm.log
tail -1 "$out/sim_arm.log" | sed 's/^/  /'
PYTHONPATH="$build/lcmtypes" "$here/.venv/bin/python" "$here/daemon/scripts/plot_arm_run.py" \
  "$out/arm.lcm" "$out/arm_frame.png" "$out/arm.png"
echo "demo: log $out/arm.lcm, plot $out/arm.png"
