//! The `photomatch` command line; see `photomatch --help`.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
