//! Reading a Markdown page as the manual's check needs it: the shell command lines of its
//! fenced blocks, its inline code spans (with the text that follows each), and shell words.

/// Where a code span stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Block {
    /// Hand-written text.
    Prose,
    /// Inside a `<!-- gen:... -->` block, written by `mjil docs --write`.
    Generated,
}

/// An inline code span: its 1-based line, its code, and the rest of its line after it.
#[derive(Debug, Clone, PartialEq)]
pub struct Span {
    pub line: usize,
    pub code: String,
    pub after: String,
    pub block: Block,
}

/// The languages whose fenced blocks hold command lines.
const SHELLS: &[&str] = &["bash", "sh", "shell", "console"];

/// Every command of the page's shell blocks, as words, with its line: continuation lines
/// joined, comments dropped, `a && b` and `a | b` split, leading `VAR=value` words and
/// redirections left out.
pub fn fenced_commands(text: &str) -> Vec<(usize, Vec<String>)> {
    let mut out = Vec::new();
    let mut shell: Option<bool> = None;
    let mut pending: Option<(usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if trimmed.starts_with("```") {
            shell = match shell {
                Some(_) => None,
                None => Some(SHELLS.contains(&trimmed.trim_start_matches('`').trim())),
            };
            continue;
        }
        if shell != Some(true) {
            continue;
        }
        let (start, mut joined) = pending.take().unwrap_or((i + 1, String::new()));
        let code = strip_comment(line);
        if let Some(cont) = code.trim_end().strip_suffix('\\') {
            joined += cont;
            joined.push(' ');
            pending = Some((start, joined));
            continue;
        }
        joined += &code;
        for command in split_commands(&shell_words(&joined)) {
            out.push((start, command));
        }
    }
    out
}

/// The line without a `#` comment outside quotes.
fn strip_comment(line: &str) -> String {
    let mut quote: Option<char> = None;
    let mut prev = ' ';
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '\'' | '"') => quote = Some(c),
            (Some(q), _) if c == q => quote = None,
            (None, '#') if prev.is_whitespace() => return line[..i].to_string(),
            _ => {}
        }
        prev = c;
    }
    line.to_string()
}

/// Words split into commands at `&&`, `||`, `;` and `|`, each without its leading
/// `VAR=value` words and its redirections (`> file`, `2>&1`).
fn split_commands(words: &[String]) -> Vec<Vec<String>> {
    let mut out = vec![Vec::new()];
    let mut skip_next = false;
    for w in words {
        if skip_next {
            skip_next = false;
            continue;
        }
        match w.as_str() {
            "&&" | "||" | ";" | "|" | "&" => out.push(Vec::new()),
            ">" | ">>" | "<" | "2>" => skip_next = true,
            _ if w.starts_with("2>") || w.starts_with('>') => {}
            _ => {
                let current = out.last_mut().expect("one command");
                let assignment = current.is_empty()
                    && w.split_once('=').is_some_and(|(k, _)| {
                        !k.is_empty() && k.chars().all(|c| c.is_ascii_uppercase() || c == '_')
                    });
                if !assignment {
                    current.push(w.clone());
                }
            }
        }
    }
    out.retain(|c| !c.is_empty());
    out
}

/// A line's words as a POSIX shell splits them: single and double quotes, backslash escapes.
pub fn shell_words(s: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut started = false;
    let mut chars = s.chars().peekable();
    let mut quote: Option<char> = None;
    while let Some(c) = chars.next() {
        match (quote, c) {
            (None, '\'' | '"') => {
                quote = Some(c);
                started = true;
            }
            (Some(q), _) if c == q => quote = None,
            (None | Some('"'), '\\') => {
                if let Some(n) = chars.next() {
                    word.push(n);
                    started = true;
                }
            }
            (None, c) if c.is_whitespace() => {
                if started {
                    words.push(std::mem::take(&mut word));
                    started = false;
                }
            }
            (None, ';') => {
                if started {
                    words.push(std::mem::take(&mut word));
                    started = false;
                }
                words.push(";".into());
            }
            _ => {
                word.push(c);
                started = true;
            }
        }
    }
    if started {
        words.push(word);
    }
    words
}

/// Every inline code span outside fenced blocks, in order.
pub fn code_spans(text: &str) -> Vec<Span> {
    let mut out = Vec::new();
    let mut fenced = false;
    let mut generated = false;
    // A span may run across a line break of wrapped prose: the open span carries over.
    let mut open: Option<(usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if trimmed.starts_with("```") {
            fenced = !fenced;
            open = None;
            continue;
        }
        if fenced {
            continue;
        }
        if trimmed.starts_with("<!-- gen:") {
            generated = true;
        }
        if trimmed.starts_with("<!-- /gen:") {
            generated = false;
        }
        let block = if generated {
            Block::Generated
        } else {
            Block::Prose
        };
        let mut rest = line;
        loop {
            match open.take() {
                Some((start, mut code)) => match rest.find('`') {
                    Some(end) => {
                        code += &rest[..end];
                        rest = &rest[end + 1..];
                        out.push(Span {
                            line: start,
                            code,
                            after: rest.to_string(),
                            block,
                        });
                    }
                    None => {
                        code += rest;
                        code.push(' ');
                        open = Some((start, code));
                        break;
                    }
                },
                None => match rest.find('`') {
                    Some(start) => {
                        rest = &rest[start + 1..];
                        open = Some((i + 1, String::new()));
                    }
                    None => break,
                },
            }
        }
        if trimmed.is_empty() {
            open = None;
        }
    }
    out
}

/// A Markdown link: its line, its target, and, when it stands in a table row, the numbers of
/// the row's other cells (`3.43x`, `98%`, `0.74`: with a point, an `x` or a `%`).
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub line: usize,
    pub target: String,
    pub row_numbers: Vec<String>,
}

/// Every link of the page outside fenced blocks.
pub fn links(text: &str) -> Vec<Link> {
    let mut out = Vec::new();
    for (i, line) in prose_lines(text) {
        let mut rest = line;
        let mut targets = Vec::new();
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(end) = after.find(')') else { break };
            targets.push(after[..end].to_string());
            rest = &after[end..];
        }
        let row = line.trim_start().starts_with('|');
        for target in targets {
            let row_numbers = if row {
                line.split('|')
                    .filter(|cell| !cell.contains(&format!("]({target})")))
                    .flat_map(numbers)
                    .collect()
            } else {
                Vec::new()
            };
            out.push(Link {
                line: i,
                target,
                row_numbers,
            });
        }
    }
    out
}

/// The lines outside fenced blocks, 1-based.
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut fenced = false;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if !fenced {
            out.push((i + 1, line));
        }
    }
    out
}

/// The measured numbers of a text: digits with a decimal point, or followed by `x` or `%`.
fn numbers(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let starts = chars[i].is_ascii_digit() && (i == 0 || !chars[i - 1].is_alphanumeric());
        if !starts {
            i += 1;
            continue;
        }
        let mut j = i;
        while j < chars.len()
            && (chars[j].is_ascii_digit()
                || (matches!(chars[j], '.' | ',')
                    && chars.get(j + 1).is_some_and(|c| c.is_ascii_digit())))
        {
            j += 1;
        }
        let measured = matches!(chars.get(j), Some('x' | '%'));
        let end = if measured { j + 1 } else { j };
        let word: String = chars[i..end].iter().collect();
        let bounded = chars.get(end).is_none_or(|c| !c.is_alphanumeric());
        if bounded && (measured || word.contains('.')) {
            out.push(word);
        }
        i = end;
    }
    out
}

/// GitHub's anchors of the page's headings: lower case, spaces to hyphens, punctuation but
/// `-` and `_` dropped.
pub fn heading_slugs(text: &str) -> Vec<String> {
    prose_lines(text)
        .into_iter()
        .filter_map(|(_, line)| {
            let title = line.strip_prefix('#')?.trim_start_matches('#');
            title.starts_with(' ').then(|| {
                title
                    .trim()
                    .to_lowercase()
                    .chars()
                    .filter_map(|c| match c {
                        ' ' => Some('-'),
                        c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
                        _ => None,
                    })
                    .collect()
            })
        })
        .collect()
}

/// Words that look like a date (`2026-12-24`) or a commit hash (7 to 40 hex digits with both
/// a digit and a letter), outside fenced blocks and the benchmarks' `<!-- bench:... -->`
/// blocks, which their script writes with the date of the run.
pub fn dated_words(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut bench = false;
    for (i, line) in prose_lines(text) {
        let trimmed = line.trim_start();
        if trimmed.starts_with("<!-- bench:") {
            bench = true;
        }
        if trimmed.starts_with("<!-- /bench:") {
            bench = false;
            continue;
        }
        if bench {
            continue;
        }
        for word in line.split(|c: char| !c.is_ascii_alphanumeric() && c != '-') {
            let date = word.len() == 10
                && word.char_indices().all(|(k, c)| match k {
                    4 | 7 => c == '-',
                    _ => c.is_ascii_digit(),
                });
            let hex = word.trim_matches('-');
            let hash = (7..=40).contains(&hex.len())
                && hex
                    .chars()
                    .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase())
                && hex.chars().any(|c| c.is_ascii_digit())
                && hex.chars().any(|c| c.is_ascii_alphabetic());
            if date || hash {
                out.push((i, word.to_string()));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_are_split_joined_and_stripped() {
        let text = "```bash\n# a comment\nA=1 mjil sac --env_name Hopper-v4 \\\n  --seed 2 # why\nls | mjil plot x && run_hw1 -n 2 > out.txt\n```\n";
        let got = fenced_commands(text);
        assert_eq!(got.len(), 4);
        assert_eq!(
            got[0],
            (3, shell_words("mjil sac --env_name Hopper-v4 --seed 2"))
        );
        assert_eq!(got[2].1, shell_words("mjil plot x"));
        assert_eq!(got[3].1, shell_words("run_hw1 -n 2"));
    }

    #[test]
    fn spans_carry_what_follows_and_cross_line_breaks() {
        let text = "The `--size` (64) and `mjil\nsac` here.\n```\n`not a span`\n```\n";
        let spans = code_spans(text);
        assert_eq!(spans.len(), 2);
        assert_eq!(spans[0].code, "--size");
        assert_eq!(spans[0].after, " (64) and `mjil");
        assert_eq!((spans[1].line, spans[1].code.as_str()), (1, "mjil sac"));
    }

    #[test]
    fn words_follow_the_shell_quotes() {
        assert_eq!(
            shell_words(r#"a "b c" 'd;e' f\ g;h"#),
            vec!["a", "b c", "d;e", "f g", ";", "h"]
        );
    }

    #[test]
    fn numbers_slugs_and_dates_are_read_as_the_checks_need() {
        assert_eq!(
            numbers("3.43x (AVX-512), 98%, 0.74 to 1,234.5; 21 ids, v4"),
            vec!["3.43x", "98%", "0.74", "1,234.5"]
        );
        assert_eq!(
            heading_slugs("# A\n## SAC — `./scripts/bench sac`\n```\n# not\n```\n"),
            vec!["a", "sac--scriptsbench-sac"]
        );
        let dated = dated_words(
            "run at 57f559c on 2026-12-24\n<!-- bench:x -->\n2026-12-21\n<!-- /bench:x -->\nfacade 1e-3",
        );
        assert_eq!(
            dated,
            vec![(1, "57f559c".to_string()), (1, "2026-12-24".to_string())]
        );
    }
}
