# photomatch: the two set-up commands are `make run` and `make test`.
CARGO ?= cargo
BIN := target/release/photomatch

.PHONY: run test bench build clean

build:
	$(CARGO) build --release --locked

## Runs the main study on the data the repo ships.
run: build
	$(BIN) run experiments/*.yaml

## Runs every test: unit, integration, end-to-end.
test:
	$(CARGO) test --locked

## Benchmarks; prints a table.
bench:
	$(CARGO) bench --locked

clean:
	$(CARGO) clean
