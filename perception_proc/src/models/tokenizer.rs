//! The "words" tokenizer: lower-case words, matched greedily against the vocabulary's words and
//! phrases of up to three words ("coke can", "remote control"); anything else is id 0.

use std::collections::HashMap;

/// Longest phrase in words.
const MAX_PHRASE: usize = 3;

/// Why a tokenizer's files cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TokenizerError {
    /// A vocabulary line holds no lower-case token.
    #[error("line {line}: {token:?} is not a lower-case token")]
    NotLowerCase {
        /// The line, 1-based.
        line: usize,
        /// What it holds.
        token: String,
    },
    /// A token is listed twice.
    #[error("line {line}: {token:?} repeats")]
    Repeats {
        /// The second line, 1-based.
        line: usize,
        /// The token.
        token: String,
    },
    /// The vocabulary lists no token.
    #[error("no tokens")]
    Empty,
    /// `vocab.json` is not a token -> id object.
    #[error("vocab.json: {0}")]
    VocabJson(String),
    /// `vocab.json` lacks a token the tokenizer needs.
    #[error("vocab.json has no {0:?}")]
    MissingToken(&'static str),
    /// A merges line is not two symbols.
    #[error("merges.txt line {0}: not two symbols")]
    Merge(usize),
}

/// A vocabulary: line k of the file is the token with id k; id 0 is unknown and padding.
#[derive(Debug, Clone, PartialEq)]
pub struct WordTokenizer {
    ids: HashMap<String, i64>,
}

impl WordTokenizer {
    /// Parses a vocabulary file's text.
    pub fn parse(text: &str) -> Result<Self, TokenizerError> {
        let mut ids = HashMap::new();
        for (k, line) in text.lines().enumerate() {
            let token = line.trim();
            if k == 0 {
                continue;
            }
            if token.is_empty() || token != token.to_lowercase() {
                return Err(TokenizerError::NotLowerCase {
                    line: k + 1,
                    token: token.to_owned(),
                });
            }
            if ids.insert(token.to_owned(), k as i64).is_some() {
                return Err(TokenizerError::Repeats {
                    line: k + 1,
                    token: token.to_owned(),
                });
            }
        }
        if ids.is_empty() {
            return Err(TokenizerError::Empty);
        }
        Ok(Self { ids })
    }

    /// Number of ids, the unknown one included.
    pub fn len(&self) -> usize {
        self.ids.len() + 1
    }

    /// Whether only the unknown id exists (never, for a parsed vocabulary).
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Whether `word` (or phrase) is in the vocabulary.
    pub fn knows(&self, phrase: &str) -> bool {
        self.ids.contains_key(phrase)
    }

    /// The ids of `words`, longest phrases first; unknown words are skipped. At most `out.len()`
    /// ids are written, the rest of `out` is 0; returns how many were written.
    pub fn encode(&self, words: &[&str], out: &mut [i64]) -> usize {
        out.fill(0);
        let mut n = 0;
        let mut i = 0;
        let mut phrase = String::new();
        while i < words.len() && n < out.len() {
            let mut matched = 0;
            for len in (1..=MAX_PHRASE.min(words.len() - i)).rev() {
                phrase.clear();
                for (k, w) in words[i..i + len].iter().enumerate() {
                    if k > 0 {
                        phrase.push(' ');
                    }
                    phrase.push_str(w);
                }
                if let Some(id) = self.ids.get(&phrase) {
                    out[n] = *id;
                    n += 1;
                    matched = len;
                    break;
                }
            }
            i += matched.max(1);
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phrases_win_over_their_words_and_unknown_words_are_skipped() {
        let t = WordTokenizer::parse("[unk]\ncan\ncoke\ncoke can\ndrink\n").unwrap();
        let mut out = [9; 4];
        assert_eq!(
            t.encode(&["the", "coke", "can", "zebra", "drink"], &mut out),
            2
        );
        assert_eq!(out, [3, 4, 0, 0]);
        assert_eq!(
            t.encode(&["coke", "drink", "can", "coke", "can"], &mut out[..2]),
            2
        );
        assert!(
            WordTokenizer::parse("[unk]\nCoke\n")
                .unwrap_err()
                .to_string()
                .contains("line 2")
        );
        assert!(
            WordTokenizer::parse("[unk]\na\na\n")
                .unwrap_err()
                .to_string()
                .contains("repeats")
        );
    }
}
