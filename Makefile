# The two commands of the README: `make demo` (the main job) and `make test` (the test suite).
.PHONY: demo test setup bench

setup:
	bash scripts/setup.sh

demo: setup
	cargo run --release --locked --bin reindiffuse -- demo --out out

test:
	bash scripts/test.sh

# The benchmarks whose results docs/robot.md records (divan, release, one thread).
bench: setup
	cargo bench --locked --bench robot_physics --bench node_stage
