#!/usr/bin/env bash
# Experiment A (paper Table II) through the node graph, without launch:
# starts hand_sim, contact_evaluator, grasp_controller and planner in the background
# on a ROS domain of its own, runs the 'experiment_a' client, stops the nodes however it ends
# and exits with the client's status.
#   scripts/experiment_a.sh [experiment_a options, e.g. --help]
# Results and node logs: results/experiment_a/<date-time>/ (or $RESULTS_DIR).
# shellcheck source=scripts/lib_nodes.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib_nodes.sh"
nodes_job experiment_a nodes_experiments.yaml experiment_a "$@"
