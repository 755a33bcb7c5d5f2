//! Helpers shared by the integration tests: test-data paths and running the `clausal` binary.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

/// A file under `tests/data/`.
pub fn data_path(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(relative)
}

/// Reads and parses a JSON file under `tests/data/`.
pub fn read_json(relative: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(data_path(relative)).expect("test data file exists");
    serde_json::from_str(&text).expect("test data is valid JSON")
}

/// Reads a JSON-lines file under `tests/data/`.
pub fn read_jsonl(relative: &str) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(data_path(relative)).expect("test data file exists");
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).expect("each line is valid JSON"))
        .collect()
}

/// Runs the `clausal` binary with arguments and optional stdin, and waits for it.
pub fn clausal(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_clausal"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("clausal binary starts");
    {
        use std::io::Write;
        let mut pipe = child.stdin.take().expect("stdin is piped");
        if let Some(text) = stdin {
            pipe.write_all(text.as_bytes())
                .expect("stdin accepts input");
        }
    }
    child.wait_with_output().expect("clausal binary finishes")
}

/// Parses a command's stdout as JSON lines.
pub fn stdout_json_lines(output: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("stdout line is JSON"))
        .collect()
}
