//! The `shepherd` binary: the command line of [`shepherd::cli`].

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(shepherd::cli::main(std::env::args_os()))
}
