//! The typed Python signatures of `mjil.run_hw1`, `mjil.sac` and the imitation methods, written
//! from the settings declarations into `mjil/_api.pyi` (`<!-- gen:stub:ALGORITHM -->` blocks),
//! so a type checker and an IDE see each setting's name, type and help.
use crate::exp::{Algorithm, Setting};

/// The stub file, under the repository root; `./scripts/docs` writes its generated blocks.
pub const STUB_FILE: &str = "bindings/python/python/mjil/_api.pyi";

/// The Python function that runs `algorithm` (run_hw1's is `run_hw1`).
fn function_name(algorithm: &str) -> &str {
    if algorithm == <crate::il::BcDagger as Algorithm>::NAME {
        "run_hw1"
    } else {
        algorithm
    }
}

/// One keyword argument: its type or None (None leaves the setting at its default).
fn parameter(s: &Setting) -> String {
    format!("    {}: {} | None = ...,\n", s.name, (s.py_type)())
}

/// A docstring line of one setting, as the runtime docstring states it (`_settings_doc`).
fn doc_line(s: &Setting) -> String {
    let text = format!(
        "{} (default: {}): {}",
        s.name,
        s.default_words(),
        s.doc_line()
    );
    // A backslash or a closing quote in a help text would end or bend the docstring.
    format!(
        "        {}\n",
        text.replace('\\', "\\\\").replace("\"\"\"", "'''")
    )
}

/// The stub of the function running `algorithm`, or None for an algorithm mjil lacks.
pub fn signature(algorithm: &str) -> Option<String> {
    let settings: &[Setting] =
        crate::with_algorithm!(algorithm, A => A::settings(), _other => return None);
    let mut out = format!(
        "def {}(\n    args: list[str] | None = None,\n    *,\n    on_iteration: \
         Callable[[int, dict[str, Any]], Any] | None = None,\n",
        function_name(algorithm)
    );
    for s in settings {
        out += &parameter(s);
    }
    out += ") -> RunResult:\n    \"\"\"Settings (by name; the command line's, with the same defaults):\n\n";
    for s in settings {
        out += &doc_line(s);
    }
    // The block's end marker follows the body on its line: "# " makes it a Python comment.
    out += "    \"\"\"\n\n# ";
    Some(out)
}
