# photomatch: the two set-up commands are `make run` and `make test`.
CARGO ?= cargo
# bash for `set -o pipefail`: a benchmark that fails must fail `make bench` through `tee`.
SHELL := /bin/bash

.PHONY: run test bench build fuzz clean

build:
	$(CARGO) build --release --locked

## Runs the main study on the data the repo ships: every experiment in experiments/.
## Reports go to reports/<experiment>/report.html; the cache to cache/.
run: build
	$(CARGO) run --release --locked --quiet -- run experiments/*.yaml

## Runs every test: unit, integration, end-to-end (builds the examples the tests drive).
test:
	$(CARGO) test --locked --no-fail-fast

## Benchmarks; each prints a table, and all of them go to target/bench.md: the pipeline
## (whole photomatch processes at 500 and 5,000 stages, beside ninja when it is installed),
## spectra, the renderer (Cornell box beside its converged reference, and Mitsuba 3 on the
## same scene in the same run when it is installed), the cost of an unused feature in
## instructions (callgrind, when valgrind is installed), calibration fits.
bench: build
	@mkdir -p target && : > target/bench.md
	set -o pipefail; $(CARGO) bench --locked --bench pipeline | tee -a target/bench.md
	set -o pipefail; $(CARGO) bench --locked --bench spectrum | tee -a target/bench.md
	set -o pipefail; $(CARGO) bench --locked --bench render | tee -a target/bench.md
	if python3 -c 'import mitsuba' 2>/dev/null; then set -o pipefail; python3 bench/mitsuba_cornell.py | tee -a target/bench.md; \
	else echo "Mitsuba 3 not installed (pip install mitsuba; Debian libllvm19): no side-by-side row" | tee -a target/bench.md; fi
	set -o pipefail; bench/unused_feature.sh | tee -a target/bench.md
	set -o pipefail; $(CARGO) bench --locked --bench calibration | tee -a target/bench.md

## Fuzzes the manifest parser for ten minutes (needs cargo-fuzz and nightly; see fuzz/README.md).
fuzz:
	cd fuzz && $(CARGO) +nightly fuzz run manifest -- -max_total_time=600

clean:
	$(CARGO) clean
