//! The `gyrocomp` command line (docs/design.md §8).

fn main() {
    std::process::exit(gyrocomp_cli::main());
}
