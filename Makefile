# The two commands of README.md: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup test lint typecheck pytest run bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install -e '.[data,sim,service,dev]'
	touch $(STAMP)

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: setup
	$(BIN)/mypy

pytest: setup
	$(BIN)/pytest

test: lint typecheck pytest

HOST ?= 127.0.0.1
PORT ?= 8000
run: setup
	$(BIN)/citf serve --model models/citf-default --host $(HOST) --port $(PORT)

bench: setup
	$(BIN)/python bench/features.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache

# The shipped default model, end to end (about 55 min on the 2-core CPU machine: 3 min of
# SUMO, 3 min of samples, then CITF and the LSTM baseline side by side, one thread and one
# core each, in two recipes: "mixed" = 3 epochs on SUMO + US-101 (~13 min) then 8 min of
# fine-tuning on US-101; "real" = 8 min on US-101 alone, seeds 0, 1, 2; two runs at a
# time, so every time-budgeted run has a core to itself). Each model ships the candidate
# with the best validation ADE (US-101 scenes $(VAL_GROUPS)); docs/results.md says what
# its single-split numbers were worth.
# The validation scenes are the ones `citf data val-groups` picks by maneuver mix (labels
# only; docs/data.md): a split by scene number alone (13, 14) held 27 speed changes in
# 4,118 windows, so it selected checkpoints for steady traffic.
DATA := data
RUNS := runs
US101 := ../shared/data/ngsim-us101-commonroad
VAL_GROUPS := 3,6,12
TRAIN_DATA := $(DATA)/samples-sumo30 $(DATA)/samples-us101 $(DATA)/samples-us101
TRAIN_ARGS := --val-data $(DATA)/samples-us101 --epochs 3 --threads 1 --seed 0 --force
TUNE_ARGS := --force --data $(DATA)/samples-us101 --val-data $(DATA)/samples-us101 \
	--config configs/finetune-us101.json --time-budget-min 8 --threads 1 --seed 0
CANDIDATES := ft us101 us101-s1 us101-s2
BEST_OF = $(BIN)/python -c "import json,sys; r=sys.argv[1:]; \
	print(min(r, key=lambda d: json.load(open(d + '/summary.json'))['best_val']['ade_m']))"

.PHONY: default-model default-data train-default
default-data: setup
	$(BIN)/citf data sumo --out $(RUNS)/sumo_30min --minutes 30 --seed 7 --noise-m 0.1 --no-progress
	$(BIN)/citf data samples $(RUNS)/sumo_30min/tracks.parquet --out $(DATA)/samples-sumo30 \
		--segment-m 250 --stride 25 --no-progress
	$(BIN)/citf data convert --format commonroad $(US101) --out $(DATA)/us101.parquet --no-progress
	$(BIN)/citf data samples $(DATA)/us101.parquet --out $(DATA)/samples-us101 --stride 1 \
		--split-by recording --group-regex 'US101-(\d+)_' --val-groups $(VAL_GROUPS) --test-groups 15,16 \
		--no-progress

default-model: default-data
	$(MAKE) train-default

# The training part of default-model alone, on data that default-data made.
train-default: setup
	for m in citf lstm; do \
		$(BIN)/citf train --data $(TRAIN_DATA) $(TRAIN_ARGS) --model $$m --out $(RUNS)/$$m-default & \
	done; wait
	for m in citf lstm; do \
		$(BIN)/citf train $(TUNE_ARGS) --model $$m --init $(RUNS)/$$m-default/last.pt \
			--out $(RUNS)/$$m-ft & \
	done; wait
	for m in citf lstm; do \
		$(BIN)/citf train $(TUNE_ARGS) --model $$m --out $(RUNS)/$$m-us101 & \
	done; wait
	for s in 1 2; do \
		for m in citf lstm; do \
			$(BIN)/citf train $(TUNE_ARGS) --model $$m --seed $$s --out $(RUNS)/$$m-us101-s$$s & \
		done; wait; \
	done
	$(BIN)/citf export $$($(BEST_OF) $(addprefix $(RUNS)/citf-,$(CANDIDATES)))/best.pt \
		--out models/citf-default --force
	cp $$($(BEST_OF) $(addprefix $(RUNS)/lstm-,$(CANDIDATES)))/best.pt $(RUNS)/lstm-final.pt

# Seed 1 of the mixed recipe for both models (~22 min): is the shipped result one lucky
# seed? Not candidates; scored on the old test scenes 15 and 16.
.PHONY: seed-check
seed-check: setup
	for m in citf lstm; do \
		( $(BIN)/citf train --data $(TRAIN_DATA) $(TRAIN_ARGS) --seed 1 --model $$m \
			--out $(RUNS)/$$m-default-s1 && \
		$(BIN)/citf train $(TUNE_ARGS) --seed 1 --model $$m \
			--init $(RUNS)/$$m-default-s1/last.pt --out $(RUNS)/$$m-ft-s1 ) & \
	done; wait
	for r in citf-default-s1 citf-ft-s1 lstm-default-s1 lstm-ft-s1; do \
		$(BIN)/citf evaluate --model $(RUNS)/$$r/best.pt $(TEST_DATA) --json $(RUNS)/eval/$$r.json; \
	done

# The paper's ablation (Models A-F) and its 25% training-data experiment on our data, with
# one small budget for every run (4 min, one thread, US-101 training scenes only).
ABLATION_ARGS := --val-data $(DATA)/samples-us101 --time-budget-min 4 --threads 1 --seed 0 --force
.PHONY: ablations
ablations: setup
	for v in A B C D E F; do \
		$(BIN)/citf train --data $(DATA)/samples-us101 $(ABLATION_ARGS) --ablation $$v \
			--out $(RUNS)/ablation-$$v > $(RUNS)/ablation-$$v.log 2>&1 & \
		if [ $$v = B ] || [ $$v = D ] || [ $$v = F ]; then wait; fi; \
	done
	$(BIN)/citf data samples $(DATA)/us101.parquet --out $(DATA)/samples-us101-25 --stride 1 \
		--split-by recording --group-regex 'US101-(\d+)_' --val-groups $(VAL_GROUPS) --test-groups 15,16 \
		--fraction 0.25 --no-progress
	$(BIN)/citf train --data $(DATA)/samples-us101-25 $(ABLATION_ARGS) --out $(RUNS)/citf-25pct

# The runs docs/results.md shows (the cross-validated baselines, and the shipped model
# scored as it is: only its urban row is held out), then the page.
TEST_DATA := --data $(DATA)/samples-us101 --split test
.PHONY: results
results: cv-baselines
	$(CV) --recipe models/citf-default --out $(RUNS)/cv/shipped
	$(BIN)/citf report --spec docs/results.spec.json

# Simulated training traffic: 4 h of highway and 2 h of urban arterial in 15-minute
# chunks over varied road shapes, demands and driver mixes (citf_core/data/sumo/batch.py),
# two chunks at a time (niced); rerunning skips finished chunks. docs/data.md gives the
# measured wall time and how the data compare with US-101 and Lankershim.
SIM_DATA := $(DATA)/sim
.PHONY: sim-data
sim-data: setup
	$(BIN)/citf data sumo-set --out $(SIM_DATA) --highway-hours 4 --urban-hours 2 \
		--chunk-minutes 15 --seed 0 --jobs 2

# Cross-validation by recording group (docs/evaluation.md). cv-data: every real scene cut
# into windows with its mirrored copy beside it (--split-by none: citf cv makes the folds),
# and the I-80 car-following windows for recipes that add them. cv-baselines: the first
# table of docs/results.md; the physics rows take 15-60 s, the two learned recipes ~1 h
# (one process and one thread each, side by side).
LANKERSHIM := ../shared/data/ngsim-lankershim-commonroad
I80 := ../shared/data/ngsim-i80-carfollowing/i80_carfollowing.parquet
CV_DATA := $(DATA)/cv
CV := $(BIN)/citf cv --protocol configs/cv/protocol.json

.PHONY: cv-data cv-baselines
cv-data: setup
	$(BIN)/citf data convert --format commonroad $(US101) --out $(DATA)/us101.parquet --no-progress
	$(BIN)/citf data convert --format commonroad $(LANKERSHIM) --out $(DATA)/lankershim.parquet \
		--no-progress
	$(BIN)/citf data convert --format i80-carfollowing $(I80) --out $(DATA)/i80.parquet --no-progress
	$(BIN)/citf data samples $(DATA)/us101.parquet --out $(CV_DATA)/us101 --stride 1 \
		--split-by none --group-regex 'US101-(\d+)_' --mirror --no-progress
	$(BIN)/citf data samples $(DATA)/lankershim.parquet --out $(CV_DATA)/lankershim --stride 1 \
		--split-by none --group-regex 'Lanker-2_(\d+)_' --mirror --no-progress
	$(BIN)/citf data samples $(DATA)/i80.parquet --out $(CV_DATA)/i80 --stride 1 --split-by none \
		--no-progress

cv-baselines: setup
	mkdir -p $(RUNS)/cv
	for m in cv ca idm; do $(CV) --recipe $$m --out $(RUNS)/cv/$$m; done
	for r in citf-real lstm-real; do \
		$(CV) --recipe configs/cv/$$r.json --out $(RUNS)/cv/$$r > $(RUNS)/cv/$$r.log 2>&1 & \
	done; wait

# The scene-centric CITF (docs/model.md) under the same protocol, two folds at a time, and
# its paired comparison with the paper's target-centric CITF (needs cv-baselines' citf-real;
# 14 min for the five folds on the 2-core machine). cv-sim-data: the simulated traffic of
# sim-data cut into 250 m scenes, one window per vehicle every 5 s (~12 min, 492K windows),
# for recipes that pretrain on it (configs/cv/citf-scene-sim-mirror.json).
.PHONY: cv-scene cv-sim-data
cv-scene: setup
	$(CV) --recipe configs/cv/citf-scene-real.json --out $(RUNS)/cv/citf-scene-real --jobs 2 \
		> $(RUNS)/cv/citf-scene-real.log 2>&1
	$(CV) --compare $(RUNS)/cv/citf-scene-real $(RUNS)/cv/citf-real \
		--out $(RUNS)/cv/compare-scene-paper.json

cv-sim-data: setup
	$(BIN)/citf data samples $(wildcard $(SIM_DATA)/highway-00[0-5]/tracks.parquet) \
		$(wildcard $(SIM_DATA)/urban-00[0-3]/tracks.parquet) --out $(CV_DATA)/sim \
		--segment-m 250 --stride 25 --split-by none --no-progress
