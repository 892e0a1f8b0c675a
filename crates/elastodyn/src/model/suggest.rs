//! "Did you mean" suggestions: the closest candidate by Levenshtein edit distance
//! (V. I. Levenshtein, "Binary codes capable of correcting deletions, insertions and reversals",
//! Soviet Physics Doklady 10 (1966) 707–710), computed by the Wagner–Fischer dynamic programme
//! (R. A. Wagner & M. J. Fischer, J. ACM 21 (1974) 168–173) on Unicode scalar values.

/// Edit distance (insertions, deletions, substitutions, each cost 1) between `a` and `b`.
pub fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    // prev[j] = distance between the first i chars of a and the first j of b.
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The candidate closest to `word` if it is close enough to be a plausible typo: distance at
/// most `max(1, len/3)` (`len` in characters of `word`), or equal ignoring ASCII case. Ties go
/// to the first candidate.
pub fn closest<'c, I>(word: &str, candidates: I) -> Option<String>
where
    I: IntoIterator<Item = &'c str>,
{
    let limit = (word.chars().count() / 3).max(1);
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = if c.eq_ignore_ascii_case(word) { 0 } else { levenshtein(word, c) };
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_suggestion_when_far_or_empty() {
        assert_eq!(closest("zzzzzz", ["junction", "name"]), None);
        assert_eq!(closest("x", std::iter::empty()), None);
    }

    #[test]
    fn distances_and_suggestions() {
        // Textbook values: kitten → sitting is 3 (Wagner & Fischer's example family), the
        // empty string is at the other's length, transposition costs 2 (no Damerau step).
        assert_eq!(levenshtein("kitten", "sitting"), 3);
        assert_eq!(levenshtein("", "abc"), 3);
        assert_eq!(levenshtein("abc", ""), 3);
        assert_eq!(levenshtein("ab", "ba"), 2);
        assert_eq!(levenshtein("größe", "grösse"), 2);
        assert_eq!(closest("juntion", ["name", "junction", "kind"]), Some("junction".into()));
        assert_eq!(closest("platfrom", ["base", "platform"]), Some("platform".into()));
        assert_eq!(closest("ICMS", ["cb", "icms"]), Some("icms".into()));
    }
}
