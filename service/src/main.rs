//! `ibri`: the IBRI tracking service's command-line tool.

fn main() -> std::process::ExitCode {
    ibri_service::cli::main()
}
