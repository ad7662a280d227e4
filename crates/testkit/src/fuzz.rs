//! Mutations of text documents for fuzzing the readers of the workspace's text formats (URDF,
//! scenario TOML) with proptest: deletions, insertions of tokens that matter to the format,
//! duplications and numbers replaced by tokens. proptest shrinks a failing case to a small
//! sequence of mutations of a known fixture.
//!
//! The number of cases is the test's default, or `PLANAR_FUZZ_CASES` when it is set (the
//! development script `scripts/fuzz.sh` runs 100,000 and more).

use proptest::prelude::*;

/// One edit of a document; positions wrap around its length and land on character boundaries.
#[derive(Clone, Debug)]
pub enum Mutation {
    /// Remove `len` bytes at `at`.
    Delete {
        /// Position.
        at: usize,
        /// Length.
        len: usize,
    },
    /// Insert token number `token` at `at`.
    Insert {
        /// Position.
        at: usize,
        /// Index into the token list.
        token: usize,
    },
    /// Repeat the `len` bytes at `at`.
    Duplicate {
        /// Position.
        at: usize,
        /// Length.
        len: usize,
    },
    /// Replace the `nth` digit (wrapping) by token number `token`.
    ReplaceNumber {
        /// Which digit.
        nth: usize,
        /// Index into the token list.
        token: usize,
    },
}

/// A strategy for one mutation with a token list of `tokens` entries.
pub fn mutation(tokens: usize) -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 1usize..40).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (any::<usize>(), 0..tokens).prop_map(|(at, token)| Mutation::Insert { at, token }),
        (any::<usize>(), 1usize..200).prop_map(|(at, len)| Mutation::Duplicate { at, len }),
        (any::<usize>(), 0..tokens).prop_map(|(nth, token)| Mutation::ReplaceNumber { nth, token }),
    ]
}

fn boundary(s: &str, at: usize) -> usize {
    let mut i = at % (s.len() + 1);
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// `text` with the mutation applied, tokens taken from `tokens`.
pub fn apply(text: &str, m: &Mutation, tokens: &[&str]) -> String {
    match *m {
        Mutation::Delete { at, len } => {
            let a = boundary(text, at);
            let b = boundary(text, a + len.min(text.len() - a));
            format!("{}{}", &text[..a], &text[b..])
        }
        Mutation::Insert { at, token } => {
            let a = boundary(text, at);
            format!("{}{}{}", &text[..a], tokens[token % tokens.len()], &text[a..])
        }
        Mutation::Duplicate { at, len } => {
            let a = boundary(text, at);
            let b = boundary(text, a + len.min(text.len() - a));
            format!("{}{}", &text[..b], &text[a..])
        }
        Mutation::ReplaceNumber { nth, token } => {
            let digits: Vec<usize> =
                text.match_indices(|c: char| c.is_ascii_digit()).map(|(i, _)| i).collect();
            if digits.is_empty() {
                return text.to_string();
            }
            let i = digits[nth % digits.len()];
            format!("{}{}{}", &text[..i], tokens[token % tokens.len()], &text[i + 1..])
        }
    }
}

/// Fixture `fixtures[which]` with every mutation applied in turn: one fuzz case's input.
pub fn mutated(fixtures: &[&str], which: usize, mutations: &[Mutation], tokens: &[&str]) -> String {
    mutations.iter().fold(fixtures[which].to_string(), |text, m| apply(&text, m, tokens))
}

/// The number of cases: `PLANAR_FUZZ_CASES` if set (and a number), else `default`.
pub fn cases(default: u32) -> u32 {
    std::env::var("PLANAR_FUZZ_CASES").ok().and_then(|v| v.trim().parse().ok()).unwrap_or(default)
}
