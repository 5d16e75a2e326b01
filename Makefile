# photomatch: the two set-up commands are `make run` and `make test`.
CARGO ?= cargo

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

## Benchmarks; each prints a table: the pipeline (whole processes), spectra, the renderer
## (Cornell box beside its converged reference), calibration fits.
bench:
	$(CARGO) build --release --locked --examples
	$(CARGO) bench --locked --bench pipeline
	$(CARGO) bench --locked --bench spectrum
	$(CARGO) bench --locked --bench render
	$(CARGO) bench --locked --bench calibration

## Fuzzes the manifest parser for ten minutes (needs cargo-fuzz and nightly; see fuzz/README.md).
fuzz:
	cd fuzz && $(CARGO) +nightly fuzz run manifest -- -max_total_time=600

clean:
	$(CARGO) clean
