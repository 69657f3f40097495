#!/usr/bin/env bash
# Towers of Hanoi demo (paper sec. VI-E) through the node graph, without launch:
# starts hand_sim, contact_evaluator, grasp_controller and planner in the background
# on a ROS domain of its own, runs the 'hanoi' client, stops the nodes however it ends
# and exits with the client's status.
#   scripts/hanoi_demo.sh [hanoi options, e.g. --help]
# Results and node logs: results/hanoi/<date-time>/ (or $RESULTS_DIR).
# shellcheck source=scripts/lib_nodes.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib_nodes.sh"
nodes_job hanoi nodes_hanoi.yaml hanoi "$@"
