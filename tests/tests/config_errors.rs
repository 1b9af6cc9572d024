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
fn a_site_file_cannot_loosen_a_hardware_limit_of_the_controller_or_the_fake_arm() {
    let file = temp_file(
        "looser.toml",
        "[robot]\ntau_max_nm = [500.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]\n",
    );
    for (binary, args) in [("controller", &[][..]), ("sim", &["arm"][..])] {
        fails_on_config(
            &workspace_bin(binary),
            args,
            &file,
            &[
                "robot.tau_max_nm[0]",
                "looser than the Panda's hardware limit 87",
            ],
        );
    }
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
