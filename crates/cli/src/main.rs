//! The `infogive` binary: a thin shell over [`infogive_cli::main_with_args`].

fn main() {
    std::process::exit(infogive_cli::main_with_args(std::env::args_os()));
}
