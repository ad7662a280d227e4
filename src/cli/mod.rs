//! Subcommands of the `planar` binary, one module each, and what they share: the failure type
//! and writing to stdout and stderr so that a closed pipe ends the program quietly.

pub mod atlas;
pub mod balance;
pub mod dynamics;
pub mod inspect;
pub mod simulate;

/// A failed command: its message, printed as one line on stderr, and its exit status (2 for
/// bad input or a failed computation, 130 for a run stopped by Ctrl-C).
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// The message.
    pub message: String,
    /// The exit status.
    pub code: u8,
}

impl From<String> for Failure {
    fn from(message: String) -> Self {
        Failure { message, code: 2 }
    }
}

impl From<&str> for Failure {
    fn from(message: &str) -> Self {
        Failure { message: message.to_string(), code: 2 }
    }
}

/// The result of a subcommand that fails only with status 2: its message.
pub type CliResult = Result<(), String>;

/// The result of a subcommand with its own exit statuses.
pub type RunResult = Result<(), Failure>;

/// Writes `s` to stdout. When stdout is closed (`planar ... | head -1`) the program ends
/// quietly with status 0: whatever it had to write to files is written before it prints.
pub fn out(s: &str) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_all(s.as_bytes()).and_then(|_| o.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        // stdout is gone some other way (a full disk behind a redirect): say so once, on stderr
        err(&format!("planar: stdout: {e}"));
        std::process::exit(2);
    }
}

/// Writes one line to stderr; a closed stderr is ignored.
pub fn err(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// `println!` through [`out`].
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::cli::out(&format!("{}\n", format_args!($($arg)*)))
    };
}
