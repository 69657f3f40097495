# shellcheck shell=bash
# Sourced by hanoi_demo.sh, experiment_a.sh and experiment_b.sh: run a client of
# icub_grasp_demos against the four nodes through the project's one launcher,
# icub_node_runner.launcher (the script's process becomes the launcher's, so a signal
# sent to the script reaches it). It reserves a ROS domain of the job's own, starts the
# nodes with their own config/<node>.yaml and then the job's YAML (sim time per node),
# waits (bounded) until wait_for_nodes sees every interface, runs the client and stops
# every node with SIGINT (then SIGTERM, then SIGKILL) however it ends: the client's end,
# an error, SIGINT (Ctrl-C) or SIGTERM. Exit status: the client's; 1 if the client
# succeeded but a node exited non-zero, 4 if the nodes did not become ready, 130 when
# interrupted.
#
#   source scripts/lib_nodes.sh
#   nodes_job <job> <nodes params yaml> <client executable> [client args...]
#
# The job is recorded to a ros2 bag in RESULTS/bag (icub_grasp_recorder's recorder_node,
# started first and stopped last) unless ICUB_RECORD=0 or the job's arguments hold
# --no-record (taken out of them here, before the client sees them).

set -euo pipefail

ICUB_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
READY_TIMEOUT_S="${READY_TIMEOUT_S:-60}"   # s (wall): longest wait for the nodes
# The client runs at a lower priority: it only watches the lock-stepped loop hand_sim ->
# contact_evaluator -> grasp_controller (its waits are in sim time), and on 2 cores it
# would otherwise take CPU from that loop every control period.
CLIENT_NICENESS="${CLIENT_NICENESS:-15}"
# In start order.
NODES=(icub_hand_sim/hand_sim_node icub_contact_evaluator/contact_evaluator_node
       icub_grasp_controller/grasp_controller_node icub_grasp_planner/planner_node)

nodes_job() {
  local job="$1" params="$2" client="$3"
  shift 3
  local install="$ICUB_ROOT/ros2_ws/install/icub_grasp_demos"
  local results="${RESULTS_DIR:-$ICUB_ROOT/results/$job/$(date +%Y%m%d-%H%M%S)}"
  local record="${ICUB_RECORD:-1}" client_args=() node_args=() record_args=()
  for arg in "$@"; do
    if [ "$arg" = --no-record ]; then record=0; else client_args+=("$arg"); fi
  done
  mkdir -p "$results/logs"
  if [ "$record" != 0 ]; then
    # First to start, last to stop: the bag holds everything the nodes published.
    node_args+=(--node icub_grasp_recorder/recorder_node)
    printf 'recorder:\n  ros__parameters:\n    output: "%s"\n' "$results/bag" \
      >"$results/logs/recorder_output.yaml"
    record_args=(--params-file "$results/logs/recorder_output.yaml")
  fi
  for node in "${NODES[@]}"; do node_args+=(--node "$node"); done
  exec "$ICUB_ROOT/scripts/run" python -m icub_node_runner.launcher --job "$job" \
    --results "$results" "${node_args[@]}" \
    --params-file "$install/share/icub_grasp_demos/config/$params" "${record_args[@]}" \
    --ready-command "$install/lib/icub_grasp_demos/wait_for_nodes --timeout $READY_TIMEOUT_S" \
    --ready-timeout "$((READY_TIMEOUT_S + 10))" --client-niceness "$CLIENT_NICENESS" \
    -- "$install/lib/icub_grasp_demos/$client" "${client_args[@]}"
}
