fn main() -> std::process::ExitCode {
    corridor::cli::main()
}
