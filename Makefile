# fly_g1 — the two commands: `make demo` (main job) and `make test` (the test suite).
# Both set the project up first (scripts/bootstrap.sh: pinned venv + colcon build; idempotent).
SHELL := /bin/bash
.DEFAULT_GOAL := help
ENV := source ./env.sh &&

.PHONY: help setup demo test test-fast fuzz lint format bench train train-r1 train-r1-base train-student-r1 study controls controls-report lock clean

help:
	@echo "make demo       set up, then the demo: headless episodes, the recorded ROS graph (intact + live reset), bag summaries"
	@echo "make test       set up, then ruff + the whole test suite (what CI runs)"
	@echo "make test-fast  tests without the slow ones"
	@echo "make fuzz       the input fuzzing soak against live nodes (FUZZ_MINUTES=30), prints its figures"
	@echo "make bench      benchmarks (headless loop, policy latency, ROS loop, recorder, whole study, RL rollout)"
	@echo "make setup      only the set-up (venv from requirements.lock, interface build)"
	@echo "make study      the whole study headless (results/study) and its report (results/study/report)"
	@echo "make train      distil models/t_graph.onnx from the reference walker (four resumable stages in runs/)"
	@echo "make train-r1   R1: the stairs residual on the frozen models/r1_base.onnx (three PPO stages) -> models/r1.onnx"
	@echo "make train-r1-base  the frozen base itself by PPO from the pretrained walker -> models/r1_base.onnx"
	@echo "make train-student-r1  re-distil T_graph from R1 (four stages; rl.select picks a snapshot -> models/t_graph.onnx)"
	@echo "make controls   the resource-matched controls: every arm x seed distilled from R1, picked, evaluated (resumable; ~8 CPU-h)"
	@echo "make controls-report  the controls table and learning curves from models/controls/*.summary.json (no training)"
	@echo "make lock       regenerate requirements.lock (pip resolution of requirements.txt)"

setup:
	@scripts/bootstrap.sh

demo: setup
	@scripts/demo.sh

lint: setup
	@$(ENV) ruff check . && ruff format --check .

test: lint
	@$(ENV) python -m pytest -q -p no:cacheprovider

test-fast: setup
	@$(ENV) python -m pytest -q -p no:cacheprovider -m "not slow"

FUZZ_MINUTES ?= 30
fuzz: setup
	@$(ENV) FLY_G1_FUZZ_SOAK=1 FLY_G1_FUZZ_MINUTES=$(FUZZ_MINUTES) FLY_G1_FUZZ_RANDOM=1 FLY_G1_FUZZ_EXAMPLES=25 \
	python -m pytest -q -s -p no:cacheprovider --timeout=$$(( $(FUZZ_MINUTES) * 60 + 600 )) \
		test/test_fuzz_inputs.py -m fuzz

format: setup
	@$(ENV) ruff format . && ruff check --fix .

bench: setup
	@$(ENV) python benchmarks/bench_headless.py && python benchmarks/bench_policy.py && python benchmarks/bench_ros.py \
	&& python benchmarks/bench_recorder.py && python benchmarks/bench_study.py && python benchmarks/bench_rl.py

study: setup
	@$(ENV) fly-g1 study && fly-g1 report results/study

controls: setup
	@$(ENV) fly-g1 controls

controls-report: setup
	@$(ENV) fly-g1 controls --report-only

train: setup
	@$(ENV) python -m fly_g1_policy.train --out runs/t_graph && \
	python -m fly_g1_policy.train --config train_takeover --out runs/t_graph_takeover && \
	python -m fly_g1_policy.train --config train_refine --out runs/t_graph_refine && \
	python -m fly_g1_policy.train --config train_phase --out runs/t_graph_phase --export models/t_graph.onnx

train-r1: setup
	@$(ENV) python -m fly_g1_policy.rl --config rl_stairs_residual_open --init-from models/r1_base.onnx \
		--out runs/r1_residual_open --iterations 7905 --which last --export runs/r1_residual_open/last.onnx && \
	python -m fly_g1_policy.rl --config rl_stairs_residual_mixed --init-from runs/r1_residual_open/last.onnx \
		--out runs/r1_residual_mixed --iterations 8370 --which last --export runs/r1_residual_mixed/last.onnx && \
	python -m fly_g1_policy.rl --config rl_stairs_residual --init-from runs/r1_residual_mixed/last.onnx \
		--out runs/r1_residual --iterations 9150 && \
	python -m fly_g1_policy.rl.average --out runs/r1_residual/average-last6.pt \
		$$(ls runs/r1_residual/snapshots/state-*.pt | tail -6) && \
	scripts/export_states.sh rl_stairs_residual runs/r1_residual/candidates runs/r1_residual/snapshots/*.pt \
		runs/r1_residual/average-last6.pt && \
	python -m fly_g1_policy.rl.select --config validation_stairs runs/r1_residual/candidates/*.onnx \
		--out runs/r1_residual/select.json --export-pick models/r1.onnx

train-r1-base: setup
	@$(ENV) python -m fly_g1_policy.rl --out runs/r1 --export models/r1_base.onnx

train-student-r1: setup
	@$(ENV) python -m fly_g1_policy.train --config train_r1 --out runs/t_graph_r1 && \
	python -m fly_g1_policy.train --config train_r1_focus --out runs/t_graph_r1_focus --which last && \
	python -m fly_g1_policy.train --config train_r1_refine --out runs/t_graph_r1_refine && \
	python -m fly_g1_policy.rl.select --controller t_graph runs/t_graph_r1_focus/last.onnx \
		runs/t_graph_r1_refine/snapshots/*.onnx \
		--out runs/t_graph_r1_refine/select.json --export-pick models/t_graph.onnx && \
	python -m fly_g1_policy.train --config train_r1_stairs --out runs/t_graph_r1_stairs && \
	python -m fly_g1_policy.train.average --out runs/t_graph_r1_stairs/average.onnx \
		runs/t_graph_r1_stairs/snapshots/it_00[1-4]?.onnx && \
	cp models/t_graph.onnx runs/t_graph_r1_stairs/stage3.onnx && \
	python -m fly_g1_policy.rl.select --controller t_graph runs/t_graph_r1_stairs/stage3.onnx \
		runs/t_graph_r1_stairs/snapshots/*.onnx runs/t_graph_r1_stairs/average.onnx \
		--out runs/t_graph_r1_stairs/select.json --export-pick models/t_graph.onnx

lock:
	@scripts/lock.sh

clean:
	rm -rf build install log .pytest_cache
