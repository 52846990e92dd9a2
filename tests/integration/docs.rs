//! The manual cannot go stale: every command line, flag and stated default in the README,
//! `docs/` and `experts/README.md` is checked against the real parsers and declarations, and
//! every generated table equals what `./scripts/docs` writes. Each check is also shown to
//! catch what it is for, on a page made here.
use std::path::Path;

use mjil::cli::manual::{
    Problem, check, check_history, check_links, check_text, commands, read_pages, write_blocks,
};

use crate::common::root;

fn problems_of(text: &str) -> Vec<Problem> {
    check_text(&root(), Path::new("page.md"), text)
}

fn assert_found(text: &str, expected: &str) {
    let problems = problems_of(text);
    assert!(
        problems.iter().any(|p| p.message.contains(expected)),
        "expected a problem saying {expected:?} in {text:?}, got {problems:#?}"
    );
}

#[test]
fn the_manual_passes_its_check() {
    let problems = check(&root()).expect("read the manual");
    let listed: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
    assert!(
        problems.is_empty(),
        "{} problems in the manual:\n{}",
        problems.len(),
        listed.join("\n")
    );
}

#[test]
fn every_command_has_its_flag_table_on_a_page() {
    let pages = read_pages(&root()).expect("read the manual");
    for (name, cmd) in commands() {
        if cmd
            .get_arguments()
            .all(|a| matches!(a.get_id().as_str(), "help" | "version"))
        {
            continue; // `mjil doctor` takes no flags
        }
        let marker = format!("<!-- gen:flags:{name} -->");
        assert!(
            pages.iter().any(|(_, text)| text.contains(&marker)),
            "no page holds {marker}"
        );
    }
}

#[test]
fn a_flag_that_does_not_exist_is_found() {
    assert_found(
        "Set `--learning_rat 1e-3` for a faster run.",
        "names --learning_rat, which no command has",
    );
    assert_found(
        "```bash\n./scripts/run_hw1 -env Hopper-v4 --no_such_flag 1\n```\n",
        "--no_such_flag",
    );
    assert_found(
        "Try `mjil sac --env_name Hopper-v4 --hiden_size 64`.",
        "--hiden_size",
    );
    // The same lines with the real names pass.
    assert!(problems_of("Set `--learning_rate 1e-3` or `--size`.").is_empty());
}

#[test]
fn a_default_that_differs_from_its_declaration_is_found() {
    assert_found(
        "The MLP has `--size` (32) units.",
        "`--size` is said to default to 32, but its declaration's default is 64",
    );
    assert_found(
        "SAC's `--tau` (default 0.05).",
        "its declaration's default is 0.005",
    );
    // A default several commands share a name for is any of theirs (run_hw1's 1000, SAC's 256).
    assert!(
        problems_of("`--batch_size` (256), `--batch_size` (1000), `--learning_rate` (5e-3)")
            .is_empty()
    );
}

#[test]
fn a_removed_command_or_a_bad_value_is_found() {
    assert_found(
        "```bash\nmjil fit --env Hopper-v4\n```\n",
        "unrecognized subcommand 'fit'",
    );
    assert_found("Run `run_hw1 --n_iter ten`.", "'ten' is not a whole number");
    assert_found(
        "```sh\nmjil sweep --param lr --values 1e-3,x -- -env Hopper-v4 -epf Hopper.pkl -ed d.pkl -exp a\n```\n",
        "--values",
    );
    assert_found(
        "```sh\nmjil tune --param nope=choice:1,2 -- -env Hopper-v4\n```\n",
        "'nope' is not a flag mjil tune can vary",
    );
    assert_found("```sh\n./scripts/no_such_script\n```\n", "does not exist");
    // A fragment in prose may leave out what is required, or a flag's value; a block may not.
    assert!(problems_of("`mjil sweep --ray` and `run_hw1 --resume data/q1_x`").is_empty());
    assert_found("```bash\nrun_hw1 --n_iter 2\n```\n", "required");
}

#[test]
fn a_generated_table_that_differs_from_its_declaration_is_found() {
    let pages = read_pages(&root()).expect("read the manual");
    let (path, text) = pages
        .iter()
        .find(|(_, t)| t.contains("<!-- gen:flags:run_hw1 -->"))
        .expect("a page with run_hw1's flags");
    let edited = text.replacen("| `--size` | 64 |", "| `--size` | 32 |", 1);
    assert_ne!(&edited, text, "the table states --size's default");
    let (written, problems) = write_blocks(path, &edited, &pages);
    assert!(problems.is_empty(), "{problems:?}");
    assert_eq!(
        &written, text,
        "writing the block gives the declarations' table back"
    );
}

#[test]
fn a_date_a_commit_hash_a_dead_link_or_an_uncited_number_is_found() {
    let history = check_history(
        Path::new("README.md"),
        "Measured at 57f559c on 2026-12-24.\n<!-- bench:x -->\n2026-12-21\n<!-- /bench:x -->\n",
    );
    let found: Vec<&str> = history.iter().map(|p| p.message.as_str()).collect();
    assert_eq!(history.len(), 2, "{found:?}");
    assert!(found[0].contains("57f559c") && found[1].contains("2026-12-24"));
    let page = "See [SAC](docs/sac.md#no-such-heading) and [gone](docs/gone.md).\n\
                | SAC | 9.99x | [bench](docs/benchmarks.md) |\n\
                | hw1 | 4.26x | [bench](docs/benchmarks.md#the-homework-run--scriptsbench-hw1) |\n";
    let problems = check_links(&root(), Path::new("README.md"), page);
    let messages: Vec<&str> = problems.iter().map(|p| p.message.as_str()).collect();
    assert_eq!(problems.len(), 3, "{messages:#?}");
    assert!(messages[0].contains("has no heading #no-such-heading"));
    assert!(messages[1].contains("docs/gone.md leads nowhere"));
    assert!(messages[2].contains("9.99x is not in docs/benchmarks.md"));
}
