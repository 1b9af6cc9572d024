//! CLIP's byte-level BPE tokenizer, read from the `vocab.json` and `merges.txt` that ship beside
//! an exported CLIP text encoder: lower-cased text split into words, numbers and punctuation,
//! each word's UTF-8 bytes mapped to printable characters, merged by rank, the last symbol of a
//! word marked `</w>`; the ids framed by `<|startoftext|>` and `<|endoftext|>` and padded with 0.

use super::tokenizer::TokenizerError;
use std::collections::HashMap;

/// Start and end of text.
const START: &str = "<|startoftext|>";
const END: &str = "<|endoftext|>";

/// A loaded tokenizer.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipTokenizer {
    vocab: HashMap<String, i64>,
    ranks: HashMap<(String, String), usize>,
    byte_chars: [char; 256],
    start: i64,
    end: i64,
}

/// GPT-2's byte-to-character table: printable bytes stand for themselves, the others for the
/// characters from U+0100 on, in byte order.
fn byte_chars() -> [char; 256] {
    let printable = |b: u32| {
        (0x21..=0x7e).contains(&b) || (0xa1..=0xac).contains(&b) || (0xae..=0xff).contains(&b)
    };
    let mut out = ['\0'; 256];
    let mut next = 256;
    for b in 0..256u32 {
        out[b as usize] = if printable(b) {
            char::from_u32(b).unwrap_or('\0')
        } else {
            next += 1;
            char::from_u32(next - 1).unwrap_or('\0')
        };
    }
    out
}

impl ClipTokenizer {
    /// Parses `vocab.json` (token -> id) and `merges.txt` (a version line, then one "a b" merge
    /// a line, best first).
    pub fn parse(vocab_json: &str, merges_txt: &str) -> Result<Self, TokenizerError> {
        let vocab: HashMap<String, i64> = serde_json::from_str(vocab_json)
            .map_err(|e| TokenizerError::VocabJson(e.to_string()))?;
        let id = |t: &'static str| vocab.get(t).copied().ok_or(TokenizerError::MissingToken(t));
        let (start, end) = (id(START)?, id(END)?);
        let mut ranks = HashMap::new();
        for (k, line) in merges_txt.lines().enumerate() {
            if k == 0 && line.starts_with("#version") || line.trim().is_empty() {
                continue;
            }
            let mut parts = line.split(' ');
            match (parts.next(), parts.next(), parts.next()) {
                (Some(a), Some(b), None) => {
                    let rank = ranks.len();
                    ranks.entry((a.to_owned(), b.to_owned())).or_insert(rank);
                }
                _ => return Err(TokenizerError::Merge(k + 1)),
            }
        }
        Ok(Self {
            vocab,
            ranks,
            byte_chars: byte_chars(),
            start,
            end,
        })
    }

    /// Token ids of `text`, framed and padded (or cut) to `out.len()`; returns how many ids
    /// are not padding.
    pub fn encode(&self, text: &str, out: &mut [i64]) -> usize {
        out.fill(0);
        if out.len() < 2 {
            return 0;
        }
        let mut ids = vec![self.start];
        for word in words(&text.to_lowercase()) {
            for symbol in self.bpe(&word) {
                // A symbol the vocabulary lacks is dropped rather than guessed.
                if let Some(id) = self.vocab.get(&symbol) {
                    ids.push(*id);
                }
            }
        }
        ids.truncate(out.len() - 1);
        ids.push(self.end);
        out[..ids.len()].copy_from_slice(&ids);
        ids.len()
    }

    /// The symbols of one word after merging.
    fn bpe(&self, word: &str) -> Vec<String> {
        let mut symbols: Vec<String> = word
            .bytes()
            .map(|b| self.byte_chars[b as usize].to_string())
            .collect();
        if let Some(last) = symbols.last_mut() {
            last.push_str("</w>");
        }
        loop {
            let best = symbols
                .windows(2)
                .enumerate()
                .filter_map(|(i, w)| {
                    self.ranks
                        .get(&(w[0].clone(), w[1].clone()))
                        .map(|r| (*r, i))
                })
                .min();
            let Some((_, i)) = best else { break };
            let (a, b) = (symbols[i].clone(), symbols[i + 1].clone());
            // Merge every occurrence of the pair, left to right.
            let mut merged = Vec::with_capacity(symbols.len());
            let mut k = 0;
            while k < symbols.len() {
                if k + 1 < symbols.len() && symbols[k] == a && symbols[k + 1] == b {
                    merged.push(format!("{a}{b}"));
                    k += 2;
                } else {
                    merged.push(symbols[k].clone());
                    k += 1;
                }
            }
            symbols = merged;
        }
        symbols
    }
}

/// CLIP's pre-tokenisation: contractions ('s 't 're 've 'm 'll 'd), runs of letters, single
/// digits, runs of other visible characters; whitespace separates.
fn words(text: &str) -> Vec<String> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        if c == '\'' {
            let rest: String = chars[i + 1..chars.len().min(i + 3)].iter().collect();
            if let Some(s) = ["re", "ve", "ll", "s", "t", "m", "d"]
                .iter()
                .find(|s| rest.starts_with(**s))
            {
                out.push(format!("'{s}"));
                i += 1 + s.len();
                continue;
            }
        }
        let start = i;
        if c.is_alphabetic() {
            while i < chars.len() && chars[i].is_alphabetic() {
                i += 1;
            }
        } else if c.is_numeric() {
            i += 1;
        } else {
            let other = |c: char| !(c.is_whitespace() || c.is_alphabetic() || c.is_numeric());
            while i < chars.len() && other(chars[i]) && (chars[i] != '\'' || i == start) {
                i += 1;
            }
        }
        out.push(chars[start..i].iter().collect());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> ClipTokenizer {
        let mut vocab = serde_json::Map::new();
        let chars = byte_chars();
        for (k, c) in chars.iter().enumerate() {
            vocab.insert(c.to_string(), k.into());
            vocab.insert(format!("{c}</w>"), (256 + k).into());
        }
        for (k, t) in ["ap", "ple</w>", "apple</w>", START, END]
            .iter()
            .enumerate()
        {
            vocab.insert((*t).into(), (512 + k).into());
        }
        let merges = "#version: 0.2\na p\nl e</w>\np le</w>\nap ple</w>\n";
        ClipTokenizer::parse(&serde_json::Value::Object(vocab).to_string(), merges).unwrap()
    }

    #[test]
    fn words_merge_by_rank_and_are_framed() {
        let t = tiny();
        assert_eq!(t.bpe("apple"), vec!["apple</w>"]);
        let mut out = [9; 8];
        let n = t.encode("An APPLE!", &mut out);
        // <sot> a n</w> apple</w> !</w> <eot> 0 0
        assert_eq!(n, 6);
        assert_eq!(out, [515, 97, 256 + 110, 514, 256 + 33, 516, 0, 0]);
        assert_eq!(
            words("it's 42 o'clock, ok?!"),
            vec!["it", "'s", "4", "2", "o", "'", "clock", ",", "ok", "?!"]
        );
        // Bytes beyond ASCII map through the byte table; long text is cut, the end kept.
        let n = t.encode(&"é ".repeat(100), &mut out);
        assert_eq!((n, out[7]), (8, 516));
        assert!(
            ClipTokenizer::parse("{}", "")
                .unwrap_err()
                .to_string()
                .contains("startoftext")
        );
    }
}
