//! The `mannequin` binary: the app (no subcommand) and the command-line interface.

#[macro_use]
mod io;
mod batch_cmd;
mod bench_cmd;
mod cli;
mod ergo_cmd;
mod export_cmd;
mod grasp_cmd;
mod motion_cmd;
mod muscle_cmd;
mod nlp_export;
mod progress;
mod solve_cmd;
mod stress_cmd;
mod study_cmd;

fn main() -> std::process::ExitCode {
    cli::run()
}
