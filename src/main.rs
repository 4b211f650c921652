//! The `rockdem` executable: everything is in [`rockdem::cli`].

fn main() -> std::process::ExitCode {
    rockdem::cli::main()
}
