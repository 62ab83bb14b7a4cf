//! `corridor`: the command line (DESIGN §6) — argument parsing and one file per command in
//! `cli/`; every stage lives in its own crate (see the README's layout table).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
