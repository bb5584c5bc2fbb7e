//! The binary starts and describes its commands.

use std::process::Command;

#[test]
fn help_lists_the_commands() {
    let out = Command::new(env!("CARGO_BIN_EXE_voltrack"))
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for command in [
        "track",
        "demo",
        "calibrate",
        "synth",
        "eval",
        "report",
        "view",
    ] {
        assert!(text.contains(command), "{text}");
    }
}

#[test]
fn an_unknown_command_fails_without_panicking() {
    let out = Command::new(env!("CARGO_BIN_EXE_voltrack"))
        .arg("fly")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}
