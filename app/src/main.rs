//! The `gyrolens` binary: the app with no arguments, the tools as subcommands.

fn main() -> std::process::ExitCode {
    gyrolens::cli::main()
}
