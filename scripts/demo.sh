#!/usr/bin/env bash
# make demo: the fly_g1 graph end to end on this machine (loopback only, its own ROS_DOMAIN_ID).
#  1. headless: one 12 s flat-ground episode at 0.5 m/s with the reference walker and with T_graph;
#  2. the ROS graph in lockstep (sim_node + policy_node + intervention_node) for the same condition,
#     inspected with `ros2 node list`, `ros2 service list`, `ros2 topic hz` and `ros2 topic echo`;
#     the graph exits by itself when the episode ends.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
source ./env.sh
export ROS_DOMAIN_ID=${FLY_G1_DEMO_DOMAIN:-$((RANDOM % 90 + 10))}
CONTROLLER=${FLY_G1_DEMO_CONTROLLER:-reference}
hr() { printf '\n\033[1m== %s\033[0m\n' "$*"; }

hr "headless episodes (flat, 0.5 m/s, 12 s)"
fly-g1 episode --controller reference
fly-g1 episode --controller t_graph
echo "(t_graph is the initialised, untrained core until the trained checkpoint lands)"

hr "ROS 2 graph in lockstep: controller=$CONTROLLER, ROS_DOMAIN_ID=$ROS_DOMAIN_ID, loopback-only Fast DDS"
LOG=$(mktemp /tmp/fly_g1_demo.XXXXXX.log)
ros2 launch fly_g1_sim graph.launch.py controller:="$CONTROLLER" exit_when_done:=true >"$LOG" 2>&1 &
LAUNCH=$!
trap 'kill -INT $LAUNCH 2>/dev/null || true; wait $LAUNCH 2>/dev/null || true' EXIT
sleep 4
hr "ros2 node list"; ros2 node list
hr "ros2 service list"; ros2 service list
hr "ros2 topic hz /joint_states (5 s; lockstep runs as fast as the policy answers)"
timeout -s INT 7 ros2 topic hz /joint_states --window 200 || true
hr "ros2 topic echo /fly_g1/joint_targets --once --no-arr"
ros2 topic echo /fly_g1/joint_targets --once --no-arr --timeout 20
wait $LAUNCH || { echo "graph exited with an error; log: $LOG"; exit 1; }
trap - EXIT
hr "episode (from sim_node's log, $LOG)"
grep -E "sim_node ready|episode over" "$LOG" | sed 's/^\[sim_node\] //'
