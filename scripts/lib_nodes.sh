# shellcheck shell=bash
# Sourced by hanoi_demo.sh, experiment_a.sh and experiment_b.sh: reserve a ROS domain of
# the job's own, start the four nodes in the background with their YAML parameters and
# sim time, wait (bounded) until they are ready, run a client, and stop every node with
# SIGINT (then SIGTERM, then SIGKILL) however the script ends: success, error or Ctrl-C.
#
#   source scripts/lib_nodes.sh
#   nodes_begin <job> <nodes params yaml>     # results folder in $RESULTS_DIR, logs in it
#   nodes_run_client <executable> [args...]   # exits the script with the client's status
#
# The job is recorded to a ros2 bag in $RESULTS_DIR/bag (icub_grasp_recorder's
# recorder_node, started first and stopped last) unless ICUB_RECORD=0 or the job's
# arguments hold --no-record (taken out of them here, before the client sees them).

set -euo pipefail

ICUB_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
READY_TIMEOUT_S="${READY_TIMEOUT_S:-60}"   # s (wall): longest wait for the nodes
# The client runs at a lower priority: it only watches the lock-stepped loop hand_sim ->
# contact_evaluator -> grasp_controller (its waits are in sim time), and on 2 cores it
# would otherwise take CPU from that loop every control period.
CLIENT_NICENESS="${CLIENT_NICENESS:-15}"
STOP_GRACE_S=5                             # s per signal, as launch escalates
NODE_PIDS=()
NODE_NAMES=()
ICUB_RECORD="${ICUB_RECORD:-1}"
_job_args=()
for _arg in "$@"; do
  if [ "$_arg" = --no-record ]; then ICUB_RECORD=0; else _job_args+=("$_arg"); fi
done
set -- "${_job_args[@]}"
unset _arg _job_args

_log() { printf '[%s] %s\n' "${JOB_NAME:-nodes}" "$*" >&2; }

_demos_config() { echo "$ICUB_ROOT/ros2_ws/install/icub_grasp_demos/share/icub_grasp_demos/config/$1"; }

# Reserve a domain id (icub_grasp_demos.local_domain: through domain_coordinator, held
# by a co-process for as long as this script runs, its stale shared-memory ports
# removed); ids are tried from 71 up, away from the ids people pick by hand.
_reserve_domain() {
  coproc DOMAIN_HOLDER { exec "$ICUB_ROOT/scripts/run" python -m icub_grasp_demos.local_domain; }
  DOMAIN_HOLDER_PID=$DOMAIN_HOLDER_PID
  local domain=''
  read -r -t 60 domain <&"${DOMAIN_HOLDER[0]}" || true
  if [ -z "$domain" ]; then
    _log "could not reserve a ROS domain id"
    exit 3
  fi
  export ROS_DOMAIN_ID="$domain"
}

_stop_pid() {
  local pid="$1" name="$2" waited
  kill -0 "$pid" 2>/dev/null || return 0
  for signal in INT TERM; do
    kill -s "$signal" "$pid" 2>/dev/null || return 0
    for ((waited = 0; waited < STOP_GRACE_S * 10; waited++)); do
      kill -0 "$pid" 2>/dev/null || return 0
      sleep 0.1
    done
    _log "$name did not stop on SIG$signal"
  done
  kill -s KILL "$pid" 2>/dev/null || true
}

# Stop the client (if running), then every node, last started first; report exit codes.
nodes_stop_all() {
  trap - EXIT INT TERM
  [ -n "${CLIENT_PID:-}" ] && _stop_pid "$CLIENT_PID" client
  local i code
  for ((i = ${#NODE_PIDS[@]} - 1; i >= 0; i--)); do
    _stop_pid "${NODE_PIDS[i]}" "${NODE_NAMES[i]}"
    code=0
    wait "${NODE_PIDS[i]}" 2>/dev/null || code=$?
    [ "$code" -ne 0 ] && _log "${NODE_NAMES[i]} exited with $code (log: $LOG_DIR/${NODE_NAMES[i]}.log)"
  done
  NODE_PIDS=()
  if [ -n "${DOMAIN_HOLDER_PID:-}" ]; then
    kill "$DOMAIN_HOLDER_PID" 2>/dev/null || true
    wait "$DOMAIN_HOLDER_PID" 2>/dev/null || true
  fi
}

_on_signal() {
  _log "interrupted: stopping the nodes"
  nodes_stop_all
  exit 130
}

# node_start <package> <executable> <params yaml>...: one node in the background (the
# job's yaml sets use_sim_time per node).
node_start() {
  local package="$1" executable="$2"
  shift 2
  local params=()
  for file in "$@"; do params+=(--params-file "$file"); done
  # In the log folder, so that files a node writes to its working directory (MuJoCo's
  # MUJOCO_LOG.TXT) stay with the results.
  (cd "$LOG_DIR" && exec "$ICUB_ROOT/scripts/run" \
    "$ICUB_ROOT/ros2_ws/install/$package/lib/$package/$executable" \
    --ros-args "${params[@]}") \
    >"$LOG_DIR/$executable.log" 2>&1 </dev/null &
  NODE_PIDS+=("$!")
  NODE_NAMES+=("$executable")
}

# nodes_begin <job> <nodes params yaml>: results folder, domain, the four nodes, readiness.
nodes_begin() {
  JOB_NAME="$1"
  local params
  params="$(_demos_config "$2")"
  RESULTS_DIR="${RESULTS_DIR:-$ICUB_ROOT/results/$JOB_NAME/$(date +%Y%m%d-%H%M%S)}"
  mkdir -p "$RESULTS_DIR/logs"
  RESULTS_DIR="$(cd "$RESULTS_DIR" && pwd)"
  LOG_DIR="$RESULTS_DIR/logs"
  export RESULTS_DIR
  if [ ! -f "$params" ]; then
    _log "missing $params: run 'make setup' first"
    exit 2
  fi
  trap nodes_stop_all EXIT
  trap _on_signal INT TERM
  _reserve_domain
  _log "ROS_DOMAIN_ID=$ROS_DOMAIN_ID, results in $RESULTS_DIR"
  if [ "$ICUB_RECORD" != 0 ]; then
    printf 'recorder:\n  ros__parameters:\n    output: "%s"\n' "$RESULTS_DIR/bag" \
      >"$LOG_DIR/recorder_output.yaml"
    node_start icub_grasp_recorder recorder_node \
      "$ICUB_ROOT/ros2_ws/install/icub_grasp_recorder/share/icub_grasp_recorder/config/recorder.yaml" \
      "$LOG_DIR/recorder_output.yaml"
  fi
  local node package executable own
  for node in icub_hand_sim/hand_sim icub_contact_evaluator/contact_evaluator \
      icub_grasp_controller/grasp_controller icub_grasp_planner/planner; do
    package="${node%/*}"
    executable="${node#*/}_node"
    # Each node's own config/<node>.yaml first (if it has one), then the job's.
    own="$ICUB_ROOT/ros2_ws/install/$package/share/$package/config/${node#*/}.yaml"
    if [ -f "$own" ]; then
      node_start "$package" "$executable" "$own" "$params"
    else
      node_start "$package" "$executable" "$params"
    fi
  done
  if ! "$ICUB_ROOT/scripts/run" "$ICUB_ROOT/ros2_ws/install/icub_grasp_demos/lib/icub_grasp_demos/wait_for_nodes" \
      --timeout "$READY_TIMEOUT_S" --pids "${NODE_PIDS[@]}" >"$LOG_DIR/wait_for_nodes.log" 2>&1; then
    _log "the nodes did not become ready within $READY_TIMEOUT_S s:"
    cat "$LOG_DIR/wait_for_nodes.log" >&2
    for name in "${NODE_NAMES[@]}"; do
      _log "----- last lines of $name.log"
      tail -n 15 "$LOG_DIR/$name.log" >&2 || true
    done
    exit 4
  fi
  _log "nodes ready: ${NODE_NAMES[*]}"
}

# nodes_run_client <executable> [args...]: run a client of icub_grasp_demos and exit with
# its status (the EXIT trap stops the nodes).
nodes_run_client() {
  local executable="$1"
  shift
  local status=0
  nice -n "$CLIENT_NICENESS" \
    "$ICUB_ROOT/scripts/run" "$ICUB_ROOT/ros2_ws/install/icub_grasp_demos/lib/icub_grasp_demos/$executable" \
    --results "$RESULTS_DIR" "$@" &
  CLIENT_PID=$!
  wait "$CLIENT_PID" || status=$?
  CLIENT_PID=''
  nodes_stop_all
  printf '[%s] results and node logs: %s\n' "$JOB_NAME" "$RESULTS_DIR"
  exit "$status"
}
