#!/usr/bin/env bash
# make demo: the fly_g1 graph end to end on this machine (loopback only, its own ROS_DOMAIN_ID).
#  1. headless: one 12 s flat-ground episode at 0.5 m/s with the reference walker and with T_graph;
#  2. the ROS graph (sim_node + policy_node with the shipped T_graph + intervention_node) recorded by
#     `ros2 bag record -a`: an intact 12 s episode in lockstep (inspected while paused, then checked by
#     an exact headless replay), and a realtime episode in which the motor-state reset is switched on live
#     with `ros2 service call` after 3 s;
#  3. the summary of both bags (`ros2 bag info`, `fly-g1 analyze`).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
set +u; source ./env.sh; set -u  # colcon setup scripts read unset variables
export ROS_DOMAIN_ID=${FLY_G1_DEMO_DOMAIN:-$((RANDOM % 90 + 10))}
CONTROLLER=${FLY_G1_DEMO_CONTROLLER:-t_graph}
BAGS=${FLY_G1_DEMO_BAGS:-bags/demo-$(date +%Y%m%d-%H%M%S)}
LOGS=$(mktemp -d /tmp/fly_g1_demo.XXXXXX)
hr() { printf '\n\033[1m== %s\033[0m\n' "$*"; }
PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill -INT "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT
wait_log() {  # wait_log FILE TEXT SECONDS
  local end=$((SECONDS + $3))
  until grep -q -- "$2" "$1" 2>/dev/null; do
    ((SECONDS < end)) || { echo "timed out waiting for '$2' in $1:"; tail -20 "$1"; exit 1; }
    sleep 0.2
  done
}

# run_graph NAME MODE LIVE_RESET: record the graph for one episode into $BAGS/NAME
run_graph() {
  local name=$1 mode=$2 live_reset=$3
  ros2 bag record -a -o "$BAGS/$name" --custom-data controller="$CONTROLLER" \
    intervention="$([[ $live_reset == yes ]] && echo live_motor_state_reset || echo none)" \
    >"$LOGS/$name.recorder.log" 2>&1 &
  local rec=$!
  PIDS+=("$rec")
  wait_log "$LOGS/$name.recorder.log" "recording to" 30
  ros2 launch fly_g1_sim graph.launch.py mode:="$mode" controller:="$CONTROLLER" start_paused:=true \
    exit_when_done:=true >"$LOGS/$name.graph.log" 2>&1 &
  local graph=$!
  PIDS+=("$graph")
  # every topic the analysis reads: the recorder discovers topics in rounds (~2 s apart), and a realtime
  # episode publishes from the un-pause on, so a topic subscribed late loses its first steps
  for topic in /fly_g1/core_state /fly_g1/joint_targets /joint_states /imu /fly_g1/odom /clock /fly_g1/events; do
    wait_log "$LOGS/$name.recorder.log" "subscribed to $topic " 60
  done
  sleep 1
  if [[ $name == intact ]]; then
    hr "ros2 node list (graph paused)"; ros2 node list
    hr "ros2 service list"; ros2 service list | grep -v "/_\|parameter" || true
  fi
  hr "$name: un-pause ($mode)"
  ros2 service call /sim_node/set_pause std_srvs/srv/SetBool "{data: false}"
  if [[ $live_reset == yes ]]; then
    hr "ros2 topic hz /joint_states (3 s, realtime 50 Hz)"
    timeout -s INT 4 ros2 topic hz /joint_states --window 100 || true
    hr "switch the motor-state reset on, live: h = 0 before every policy call"
    ros2 service call /fly_g1/intervention/motor_state_reset std_srvs/srv/SetBool "{data: true}" ||
      echo "(the episode had already ended)"
  fi
  wait "$graph" || { echo "graph exited with an error; log: $LOGS/$name.graph.log"; exit 1; }
  kill -INT "$rec"
  wait "$rec" || true
  grep -E "episode over" "$LOGS/$name.graph.log" | sed 's/^\[sim_node\] //' || true
}

hr "headless episodes (flat, 0.5 m/s, 12 s)"
fly-g1 episode --controller reference
fly-g1 episode --controller t_graph

hr "ROS 2 graph: controller=$CONTROLLER, ROS_DOMAIN_ID=$ROS_DOMAIN_ID, loopback-only Fast DDS, bags in $BAGS"
run_graph intact lockstep no
run_graph reset_live realtime yes

for name in intact reset_live; do
  hr "ros2 bag info $BAGS/$name"
  ros2 bag info "$BAGS/$name"
done
hr "exact replay of the intact episode (headless re-simulation vs the bag)"
fly-g1 replay-check "$BAGS/intact"
# The lockstep bag holds every call by construction; a realtime one lacks the calls the policy did not answer
# within their period, which the analysis refuses to fill in (fly-g1 analyze names them).
hr "fly-g1 analyze (the lockstep bag)"
fly-g1 analyze "$BAGS/intact" --out "$BAGS/analysis" --no-images
trap - EXIT
