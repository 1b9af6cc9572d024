//! Bad configuration files: every way a file can be wrong is named, for processes and launcher.

use igrasp_tests::harness::{fails_on_config, temp_file, workspace_bin};
use std::path::Path;

#[test]
fn unknown_key_wrong_type_and_bad_syntax_are_named() {
    let controller = workspace_bin("controller");
    fails_on_config(
        &controller,
        &[],
        &temp_file("typo.toml", "[controller]\nstifness = 3\n"),
        &["unknown field `stifness`", "controller"],
    );
    fails_on_config(
        &controller,
        &[],
        &temp_file("type.toml", "[controller]\npoll_period_us = \"fast\"\n"),
        &["controller.poll_period_us"],
    );
    fails_on_config(
        &controller,
        &[],
        &temp_file("syntax.toml", "[planner\n"),
        &["line 1"],
    );
}

#[test]
fn the_launcher_refuses_a_bad_file_before_starting_anything() {
    let file = temp_file(
        "launcher.toml",
        "[controller]\nstiffness_nm_per_rad = [1.0, 2.0]\n",
    );
    fails_on_config(
        &workspace_bin("igrasp"),
        &["run", "--profile", "hil"],
        &file,
        &["controller.stiffness_nm_per_rad"],
    );
}

#[test]
fn a_missing_file_is_named() {
    fails_on_config(
        &workspace_bin("planner_proc"),
        &[],
        Path::new("/nonexistent/igrasp-site.toml"),
        &["cannot read"],
    );
}
