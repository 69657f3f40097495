# Every target sets up what is missing first (scripts/setup.sh skips what is current).
.PHONY: setup lint test demo experiments bench clean

setup:
	@bash scripts/setup.sh

lint: setup
	scripts/run ruff check .

test: lint
	scripts/run python -m pytest

demo: setup
	scripts/hanoi_demo.sh

experiments: setup
	scripts/experiment_a.sh
	scripts/experiment_b.sh

bench: setup
	@for bench in bench/*_bench.py; do echo "== $$bench"; scripts/run python $$bench || exit 1; done

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .venv/.icub_grasp
