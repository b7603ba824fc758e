//! The `gyrocomp` command line (DESIGN §8).

fn main() {
    std::process::exit(gyrocomp::cli::main());
}
