//! `haff` command line: parse → checked options → run → report (hyperfine's flow).

use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match haff::cli::parse_args() {
        Ok(cli) => cli,
        Err(e) => return haff::cli::report_parse_error(e),
    };
    match haff::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("Error: {}", haff::cli::error_line(&e));
            ExitCode::from(haff::cli::exit_code(&e))
        }
    }
}
