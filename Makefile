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

# The shipped default model (about 2 h after make cv-lanes-data on the 2-core CPU machine:
# the five folds, two at a time, whose held-out metrics the manifest records, then the
# final run): the recipe that the cross-validation chose
# (configs/cv/screen/i80-C-short-lanes2-ahead3-k12-6ep-last.json: the scene-centric CITF
# reading absolute pair features, the paper's Model C, with 12 neighbours chosen reaching
# down the road and its own and next lanes first, on both domains' real scenes with their
# mirrored, smoothed and thinned copies, the windows of their young tracks (seen 1-3 s)
# and the I-80 car-following windows, 6 epochs, the last checkpoint;
# docs/default-model.md, docs/results.md), trained on every fold, its last checkpoint
# exported (TorchScript and ONNX) with the recipe's held-out metrics (the final run has no
# held-out data of its own). Finished folds are not trained again.
DATA := data
RUNS := runs
US101 := ../shared/data/ngsim-us101-commonroad
DEFAULT_RECIPE := configs/cv/screen/i80-C-short-lanes2-ahead3-k12-6ep-last.json
DEFAULT_RUN := $(RUNS)/cv/screen-i80-C-short-lanes2-ahead3-k12-6ep-last
# Its windows: the protocol's scored windows, with 12 neighbours reaching down the road,
# the part of a distance across the target's heading counted twice.
LANES_PROTOCOL := configs/cv/protocol-lanes2-ahead3-k12.json
# The same with 8 epochs and the best checkpoint on an inner fold, shipped before.
LANES8_RECIPE := configs/cv/screen/i80-C-short-lanes2-ahead3-k12.json
LANES8_RUN := $(RUNS)/cv/screen-i80-C-short-lanes2-ahead3-k12
# The same with all of a distance counted alike, shipped before.
AHEAD_RECIPE := configs/cv/screen/i80-C-short-ahead3-k12.json
AHEAD_RUN := $(RUNS)/cv/screen-i80-C-short-ahead3-k12
AHEAD_PROTOCOL := configs/cv/protocol-ahead3-k12.json
# The same with the 8 nearest neighbours, shipped before.
SHORT_RECIPE := configs/cv/screen/i80-C-short.json
SHORT_RUN := $(RUNS)/cv/screen-i80-C-short
# The same without the young tracks' windows, shipped before.
I80_C_RECIPE := configs/cv/screen/i80-C.json
I80_C_RUN := $(RUNS)/cv/screen-i80-C
# Model C without the I-80 windows, shipped before: the results page's tables are its.
C_RECIPE := configs/cv/ablation/citf-scene-real-aug-8ep-C.json
C_RUN := $(RUNS)/cv/ablation-aug8-C-5folds
DEFAULT_PROTOCOL := configs/cv/protocol-aug.json
# The same scored windows with the young tracks' windows beside them to train on.
SHORT_PROTOCOL := configs/cv/protocol-aug-short.json
# The paper's full model (its Model F) under the same recipe, shipped before Model C: the
# ablation and the missing-frame experiments are read against it.
PAPER_F_RECIPE := configs/cv/citf-scene-real-aug-8ep.json
PAPER_F_RUN := $(RUNS)/cv/citf-scene-real-aug-8ep

.PHONY: default-model train-default us101-split-data
default-model: cv-lanes-data
	$(MAKE) train-default

# The training part of default-model alone, on data that cv-lanes-data made.
train-default: setup
	$(BIN)/citf cv --protocol $(LANES_PROTOCOL) --recipe $(DEFAULT_RECIPE) \
		--out $(DEFAULT_RUN) --jobs 2
	$(BIN)/citf cv --protocol $(LANES_PROTOCOL) --recipe $(DEFAULT_RECIPE) \
		--out $(DEFAULT_RUN) --final --threads 2
	$(BIN)/citf export $(DEFAULT_RUN)/final/stage-0/last.pt --out models/citf-default --force \
		--onnx --cv-report $(DEFAULT_RUN)/cv.json
	$(MAKE) shipped-quality

# docs/figures/live-view.png, taken by the live view's browser test (needs chromium).
.PHONY: screenshots
screenshots: setup
	CITF_WRITE_SCREENSHOTS=1 $(BIN)/pytest tests/service/test_live_view.py -k headless_browser

# The numbers tests/citf_core/evaluation/test_shipped_model.py holds the shipped model to
# (three real scenes, about a minute).
.PHONY: shipped-quality
shipped-quality: setup
	$(BIN)/python tests/citf_core/evaluation/test_shipped_model.py

# US-101 split by scene number (validation 3, 6, 12; test 15, 16) for single-split
# experiments (citf train --val-data; docs/training.md), which predate the protocol.
VAL_GROUPS := 3,6,12
us101-split-data: setup
	mkdir -p $(DATA)
	$(BIN)/citf data convert --format commonroad $(US101) --out $(DATA)/us101.parquet --no-progress
	$(BIN)/citf data samples $(DATA)/us101.parquet --out $(DATA)/samples-us101 --stride 1 \
		--split-by recording --group-regex 'US101-(\d+)_' --val-groups $(VAL_GROUPS) --test-groups 15,16 \
		--no-progress

# The paper's ablation (Models A-E against F, the paper's full model under the recipe) and
# its 25 %-data experiment under the protocol: F's recipe with one change each (and with
# another seed, the run-to-run spread they are read against, and Model C at that seed),
# folds 1 and 3 (about 1.7 h on the 2 cores), beside F's, the LSTM's and CV's runs on
# those folds (scored again, minutes).
ABLATIONS := A B C D E 25pct seed1 C-seed1
.PHONY: cv-ablations cv-missing
cv-ablations: cv-aug-data
	for v in $(ABLATIONS); do \
		$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) \
			--recipe configs/cv/ablation/citf-scene-real-aug-8ep-$$v.json \
			--out $(RUNS)/cv/ablation-aug8-$$v --run-folds 1,3 --jobs 2 || exit 1; \
	done
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe $(PAPER_F_RUN) \
		--out $(PAPER_F_RUN)-folds13 --run-folds 1,3
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe $(RUNS)/cv/lstm-real-aug-8ep \
		--out $(RUNS)/cv/lstm-real-aug-8ep-folds13 --run-folds 1,3
	$(CV) --recipe cv --out $(RUNS)/cv/cv-folds13 --run-folds 1,3

# Screens of one change each to Model C's recipe (shipped then), folds 1 and 3, each paired
# with C's own folds 1 and 3 (trained again if cv-ablations has not: deterministic, the
# same numbers): the maneuver heads reading the neighbours, 12 epochs instead of 8, the
# I-80 car-following windows added to the training data (about 1.7 h in all on the 2
# cores: 26 min each for the last two, 50 min for C's and the first side by side). docs/results.md gives what they found.
SCREENS := maneuver-neighbours aug-12ep-C i80-C
.PHONY: cv-screens
cv-screens: cv-aug-data
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe $(C_RECIPE) \
		--out $(RUNS)/cv/ablation-aug8-C --run-folds 1,3 --jobs 2
	for s in $(SCREENS); do \
		$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe configs/cv/screen/$$s.json \
			--out $(RUNS)/cv/screen-$$s --run-folds 1,3 --jobs 2 || exit 1; \
		$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --compare $(RUNS)/cv/screen-$$s \
			$(RUNS)/cv/ablation-aug8-C --run-folds 1,3 --out $(RUNS)/cv/screen-$$s-vs-C.json \
			|| exit 1; \
	done

# Screens of one change to the recipe shipped before the young tracks' windows (i80-C),
# folds 1 and 3, each paired with its folds 1 and 3 (finished folds are not trained
# again): the maneuver cross-entropy weighted 3, a mode head, the young tracks' windows
# (19-23 min each for the two folds side by side on the 2 cores; the last reads
# cv-short-data's samples), then the LSTM baseline with that recipe (54 min). Then the
# neighbours reaching down the road, 8 and 12 of them, against the young tracks' recipe
# (22-30 min each).
SHIPPED_SCREENS := i80-C-ce3 i80-C-mode-head
.PHONY: cv-screens-shipped
cv-screens-shipped: cv-aug-data cv-short-data cv-ahead-data
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe $(I80_C_RECIPE) \
		--out $(I80_C_RUN) --run-folds 1,3 --jobs 2
	for s in $(SHIPPED_SCREENS); do \
		$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe configs/cv/screen/$$s.json \
			--out $(RUNS)/cv/screen-$$s --run-folds 1,3 --jobs 2 || exit 1; \
		$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --compare $(RUNS)/cv/screen-$$s \
			$(I80_C_RUN) --run-folds 1,3 --out $(RUNS)/cv/screen-$$s-vs-i80.json \
			|| exit 1; \
	done
	$(BIN)/citf cv --protocol $(SHORT_PROTOCOL) --recipe $(SHORT_RECIPE) \
		--out $(SHORT_RUN) --run-folds 1,3 --jobs 2
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --compare $(SHORT_RUN) $(I80_C_RUN) \
		--run-folds 1,3 --out $(RUNS)/cv/screen-i80-C-short-vs-i80.json
	$(BIN)/citf cv --protocol $(SHORT_PROTOCOL) --recipe configs/cv/screen/lstm-i80-short.json \
		--out $(RUNS)/cv/screen-lstm-i80-short --run-folds 1,3 --jobs 2
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --compare $(SHORT_RUN) \
		$(RUNS)/cv/screen-lstm-i80-short --run-folds 1,3 --out $(RUNS)/cv/short-vs-lstm-short.json
	$(BIN)/citf cv --protocol configs/cv/protocol-ahead3.json \
		--recipe configs/cv/screen/i80-C-short-ahead3.json \
		--out $(RUNS)/cv/screen-i80-C-short-ahead3 --run-folds 1,3 --jobs 2
	$(BIN)/citf cv --protocol $(AHEAD_PROTOCOL) --recipe $(AHEAD_RECIPE) \
		--out $(AHEAD_RUN) --run-folds 1,3 --jobs 2
	for r in screen-i80-C-short-ahead3 screen-i80-C-short-ahead3-k12; do \
		$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --compare $(RUNS)/cv/$$r $(SHORT_RUN) \
			--run-folds 1,3 --out $(RUNS)/cv/$$r-vs-short.json || exit 1; \
	done

# Screens of the neighbour table shipped before (cv-reach-data's), folds 1 and 3, each
# paired with that recipe's folds 1 and 3 (28-29 min a screen, the two folds side by side;
# finished folds are not trained again). The third, lanes first, is the shipped table.
REACH_SCREENS := ahead3-k16 ahead5-k12 lanes2-ahead3-k12
.PHONY: cv-screens-reach
cv-screens-reach: cv-aug-data cv-ahead-data cv-reach-data
	$(BIN)/citf cv --protocol $(AHEAD_PROTOCOL) --recipe $(AHEAD_RECIPE) \
		--out $(AHEAD_RUN) --run-folds 1,3 --jobs 2
	for s in $(REACH_SCREENS); do \
		$(BIN)/citf cv --protocol configs/cv/protocol-$$s.json \
			--recipe configs/cv/screen/i80-C-short-$$s.json \
			--out $(RUNS)/cv/screen-i80-C-short-$$s --run-folds 1,3 --jobs 2 || exit 1; \
		$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --compare \
			$(RUNS)/cv/screen-i80-C-short-$$s $(AHEAD_RUN) --run-folds 1,3 \
			--out $(RUNS)/cv/screen-$$s-vs-shipped.json || exit 1; \
	done

# Screens of lanes first (8 epochs, shipped before), folds 1 and 3, each paired with its
# folds 1 and 3: the maneuver heads reading the neighbours, and 6 epochs with the last
# checkpoint, the shipped recipe (28-37 min a fold on one thread; finished folds are not
# trained again). Then the LSTM with the shipped schedule beside the LSTM of 8 epochs
# (36 min a fold on one thread, two side by side).
LANES_SCREENS := mn 6ep-last
.PHONY: cv-screens-lanes
cv-screens-lanes: cv-aug-data cv-short-data cv-lanes-data
	$(BIN)/citf cv --protocol $(LANES_PROTOCOL) --recipe $(LANES8_RECIPE) \
		--out $(LANES8_RUN) --run-folds 1,3 --jobs 2
	for s in $(LANES_SCREENS); do \
		$(BIN)/citf cv --protocol $(LANES_PROTOCOL) \
			--recipe configs/cv/screen/i80-C-short-lanes2-ahead3-k12-$$s.json \
			--out $(LANES8_RUN)-$$s --run-folds 1,3 --jobs 2 || exit 1; \
		$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --compare $(LANES8_RUN)-$$s \
			$(LANES8_RUN) --run-folds 1,3 --out $(RUNS)/cv/screen-lanes2-$$s-vs-lanes2.json \
			|| exit 1; \
	done
	for s in lstm-i80-short lstm-i80-short-6ep-last; do \
		$(BIN)/citf cv --protocol $(SHORT_PROTOCOL) --recipe configs/cv/screen/$$s.json \
			--out $(RUNS)/cv/screen-$$s --run-folds 1,3 --jobs 2 || exit 1; \
	done
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --compare \
		$(RUNS)/cv/screen-lstm-i80-short-6ep-last $(RUNS)/cv/screen-lstm-i80-short \
		--run-folds 1,3 --out $(RUNS)/cv/screen-lstm-6ep-last-vs-lstm.json

# Screens of cheaper model shapes, folds 1 and 3 (two side by side, one core each, about
# 30-40 min a fold; finished folds are not trained again), each paired with the shipped
# recipe's folds 1 and 3 (docs/results.md): F_theta once instead of eq. 39's twice (decoder_layers 1), tokens of
# 24 channels instead of 36 (stream_dim 8), the Leanformer's rank 4 instead of 8.
SPEED_SCREENS := dec1 s8 k4
.PHONY: cv-screens-speed
cv-screens-speed: cv-lanes-data
	$(BIN)/citf cv --protocol $(LANES_PROTOCOL) --recipe $(DEFAULT_RECIPE) --out $(DEFAULT_RUN) \
		--run-folds 1,3 --jobs 2
	for s in $(SPEED_SCREENS); do \
		$(BIN)/citf cv --protocol $(LANES_PROTOCOL) \
			--recipe configs/cv/screen/i80-C-short-lanes2-ahead3-k12-6ep-last-$$s.json \
			--out $(DEFAULT_RUN)-$$s --run-folds 1,3 --jobs 2 || exit 1; \
		$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --compare $(DEFAULT_RUN)-$$s \
			$(DEFAULT_RUN) --run-folds 1,3 --out $(RUNS)/cv/screen-$$s-vs-shipped.json \
			|| exit 1; \
	done

# The rank 4 (the one speed screen that kept the accuracy on folds 1 and 3) on all five
# folds, paired with the shipped recipe's five (docs/results.md: not adopted).
.PHONY: cv-k4-folds
cv-k4-folds: cv-lanes-data
	$(BIN)/citf cv --protocol $(LANES_PROTOCOL) --recipe $(DEFAULT_RECIPE) --out $(DEFAULT_RUN) \
		--jobs 2
	$(BIN)/citf cv --protocol $(LANES_PROTOCOL) \
		--recipe configs/cv/screen/i80-C-short-lanes2-ahead3-k12-6ep-last-k4.json \
		--out $(DEFAULT_RUN)-k4 --jobs 2
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --compare $(DEFAULT_RUN)-k4 $(DEFAULT_RUN) \
		--out $(RUNS)/cv/k4-vs-shipped-5f.json

# The paper's missing-data sets (3, 5, 8 history frames dropped and refilled) under the
# protocol: F's and Model C's fold models scored again on them (minutes each; CV reads
# only the current step, which no set drops, so its row is the same).
cv-missing: setup
	for run in $(PAPER_F_RUN) $(C_RUN); do for k in 3 5 8; do \
		$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe $$run \
			--out $$run-drop$$k --drop-frames $$k || exit 1; \
	done; done

# The runs docs/results.md and docs/default-model.md show, then the pages: the physics
# baselines, the default recipe's folds and final model (make train-default), F's folds
# and the recipes judged beside them, the LSTM with the same recipe, the ablations and the
# missing-data scores. The earlier recipes of results.md's last sections (make
# cv-baselines cv-scene, and configs/cv/citf-scene-*.json) are quoted there as they were
# measured; their runs are not needed to build the page.
.PHONY: results
results: cv-data cv-aug-data cv-short-data cv-ahead-data cv-lanes-data
	for m in cv ca idm; do $(CV) --recipe $$m --out $(RUNS)/cv/$$m || exit 1; done
	$(MAKE) train-default
	$(BIN)/citf cv --protocol $(LANES_PROTOCOL) --recipe $(LANES8_RECIPE) --out $(LANES8_RUN) \
		--jobs 2
	$(BIN)/citf cv --protocol $(AHEAD_PROTOCOL) --recipe $(AHEAD_RECIPE) --out $(AHEAD_RUN) \
		--jobs 2
	for s in lstm-i80-short lstm-i80-short-6ep-last; do \
		$(BIN)/citf cv --protocol $(SHORT_PROTOCOL) --recipe configs/cv/screen/$$s.json \
			--out $(RUNS)/cv/screen-$$s --jobs 2 || exit 1; \
	done
	$(BIN)/citf cv --protocol $(SHORT_PROTOCOL) --recipe $(SHORT_RECIPE) --out $(SHORT_RUN) \
		--jobs 2
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe $(I80_C_RECIPE) --out $(I80_C_RUN) \
		--jobs 2
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe $(C_RECIPE) --out $(C_RUN) --jobs 2
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe $(PAPER_F_RECIPE) \
		--out $(PAPER_F_RUN) --jobs 2
	$(CV) --recipe configs/cv/citf-scene-real-mirror-8ep.json \
		--out $(RUNS)/cv/citf-scene-real-mirror-8ep --jobs 2
	$(CV) --recipe configs/cv/citf-scene-real-mirror-14ep.json \
		--out $(RUNS)/cv/citf-scene-real-mirror-14ep --jobs 2
	$(BIN)/citf cv --protocol $(DEFAULT_PROTOCOL) --recipe configs/cv/lstm-real-aug-8ep.json \
		--out $(RUNS)/cv/lstm-real-aug-8ep --jobs 2
	$(MAKE) cv-ablations cv-missing
	$(BIN)/citf report --spec docs/results.spec.json
	$(BIN)/citf report --spec docs/default-model.spec.json --out docs/default-model.md \
		--figures docs/figures/default-model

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
	mkdir -p $(DATA)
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

# The same scenes with three derived copies of each beside it, for recipes that train on
# them (configs/cv/protocol-aug.json): mirrored, smoothed as a tracker's filter would, and
# thinned to a quarter of the vehicles as one vehicle's sensors would see them.
.PHONY: cv-aug-data
cv-aug-data: cv-data
	$(BIN)/citf data samples $(DATA)/us101.parquet --out $(DATA)/cv-aug/us101 --stride 1 \
		--split-by none --group-regex 'US101-(\d+)_' --mirror --smooth --thin 0.25 --no-progress
	$(BIN)/citf data samples $(DATA)/lankershim.parquet --out $(DATA)/cv-aug/lankershim \
		--stride 1 --split-by none --group-regex 'Lanker-2_(\d+)_' --mirror --smooth --thin 0.25 \
		--no-progress

# The same with every young track's windows (seen 1-3 s) beside them, for recipes that
# train on them (configs/cv/protocol-aug-short.json; 21-27 s a domain, both side by side).
.PHONY: cv-short-data
cv-short-data: cv-data
	$(BIN)/citf data samples $(DATA)/us101.parquet --out $(DATA)/cv-aug-short/us101 --stride 1 \
		--split-by none --group-regex 'US101-(\d+)_' --mirror --smooth --thin 0.25 \
		--short-history 1.0 --no-progress
	$(BIN)/citf data samples $(DATA)/lankershim.parquet --out $(DATA)/cv-aug-short/lankershim \
		--stride 1 --split-by none --group-regex 'Lanker-2_(\d+)_' --mirror --smooth --thin 0.25 \
		--short-history 1.0 --no-progress

# The same windows with the neighbours chosen reaching down the road (a vehicle ahead
# counts 3 times nearer; docs/data.md), 12 of them (the shipped recipe's,
# configs/cv/protocol-ahead3-k12.json) and 8 (a screen's, configs/cv/protocol-ahead3.json),
# with the I-80 windows cut the same way; about 1.5 min a set.
AHEAD_DATA := $(DATA)/cv-ahead3-k12
# ahead_samples,FOLDER,K,AHEAD SCALE[,MORE OPTIONS]
define ahead_samples
	$(BIN)/citf data samples $(DATA)/us101.parquet --out $(1)/us101 --stride 1 \
		--split-by none --group-regex 'US101-(\d+)_' --mirror --smooth --thin 0.25 \
		--short-history 1.0 --neighbor-ahead-scale $(3) --max-neighbors $(2) $(4) --no-progress
	$(BIN)/citf data samples $(DATA)/lankershim.parquet --out $(1)/lankershim \
		--stride 1 --split-by none --group-regex 'Lanker-2_(\d+)_' --mirror --smooth --thin 0.25 \
		--short-history 1.0 --neighbor-ahead-scale $(3) --max-neighbors $(2) $(4) --no-progress
	$(BIN)/citf data samples $(DATA)/i80.parquet --out $(1)/i80 --stride 1 \
		--split-by none --neighbor-ahead-scale $(3) --max-neighbors $(2) $(4) --no-progress
endef
.PHONY: cv-ahead-data cv-lanes-data cv-reach-data
cv-ahead-data: cv-data
	$(call ahead_samples,$(AHEAD_DATA),12,3)
	$(call ahead_samples,$(DATA)/cv-ahead3,8,3)

# The shipped recipe's table: 12, ahead counted 3 times nearer, the part of a distance
# across the target's heading counted twice (its own and next lanes first); 1.5 min.
LANES_DATA := $(DATA)/cv-lanes2-ahead3-k12
cv-lanes-data: cv-data
	$(call ahead_samples,$(LANES_DATA),12,3,--neighbor-lateral-scale 2)

# The tables screened around the one shipped before it (cv-ahead-data's 12), for
# cv-screens-reach: 16 neighbours; 12 with a vehicle ahead counted 5 times nearer; and
# lanes first. About 1.5 min a set.
cv-reach-data: cv-lanes-data
	$(call ahead_samples,$(DATA)/cv-ahead3-k16,16,3)
	$(call ahead_samples,$(DATA)/cv-ahead5-k12,12,5)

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
