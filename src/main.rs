//! `haff` command line: parse → checked options → run → report (hyperfine's flow).

use std::process::ExitCode;

fn main() -> ExitCode {
    haff::cli::default_sigpipe();
    haff::cli::install_output_error_hook();
    let cli = match haff::cli::parse_args() {
        Ok(cli) => cli,
        Err(e) => return haff::cli::report_parse_error(e),
    };
    match haff::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("Error: {}", haff::cli::error_chain(&e));
            ExitCode::from(haff::cli::exit_code(&e))
        }
    }
}
