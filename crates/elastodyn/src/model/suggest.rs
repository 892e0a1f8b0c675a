//! "Did you mean" suggestions: the closest candidate by edit distance. [`levenshtein`] is the
//! classic distance (V. I. Levenshtein, "Binary codes capable of correcting deletions,
//! insertions and reversals", Soviet Physics Doklady 10 (1966) 707–710) by the Wagner–Fischer
//! dynamic programme (R. A. Wagner & M. J. Fischer, J. ACM 21 (1974) 168–173); [`typo_distance`]
//! adds the transposition of adjacent characters at cost 1 (the "optimal string alignment"
//! form of F. J. Damerau, "A technique for computer detection and correction of spelling
//! errors", Comm. ACM 7 (1964) 171–176), since swapped letters are the commonest typo. Both
//! work on Unicode scalar values.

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

/// Edit distance with insertions, deletions, substitutions and transpositions of adjacent
/// characters, each cost 1, no substring edited twice (optimal string alignment).
pub fn typo_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let w = b.len() + 1;
    // d[i * w + j] = distance between a[..i] and b[..j].
    let mut d = vec![0usize; (a.len() + 1) * w];
    for (j, cell) in d.iter_mut().enumerate().take(w) {
        *cell = j;
    }
    for i in 1..=a.len() {
        d[i * w] = i;
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[(i - 1) * w + j - 1] + cost)
                .min(d[(i - 1) * w + j] + 1)
                .min(d[i * w + j - 1] + 1);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[(i - 2) * w + j - 2] + 1);
            }
            d[i * w + j] = v;
        }
    }
    d[a.len() * w + b.len()]
}

/// The candidate closest to `word` by [`typo_distance`] if it is close enough to be a plausible typo: distance at
/// most `max(1, len/3)` (`len` in characters of `word`), or equal ignoring ASCII case. Ties go
/// to the first candidate.
pub fn closest<'c, I>(word: &str, candidates: I) -> Option<String>
where
    I: IntoIterator<Item = &'c str>,
{
    let limit = (word.chars().count() / 3).max(1);
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = if c.eq_ignore_ascii_case(word) { 0 } else { typo_distance(word, c) };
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
        // Transpositions count 1; OSA is not a metric: "ca" → "abc" is 3, not 2 (Damerau's
        // restricted form; the unrestricted distance would be 2).
        assert_eq!(typo_distance("ab", "ba"), 1);
        assert_eq!(typo_distance("platfrom", "platform"), 1);
        assert_eq!(typo_distance("ca", "abc"), 3);
        assert_eq!(typo_distance("kitten", "sitting"), 3);
        assert_eq!(typo_distance("", "ab"), 2);
        assert_eq!(closest("nmae", ["name", "kind"]), Some("name".into()));
        assert_eq!(closest("icsm", ["cb", "icms"]), Some("icms".into()));
        assert_eq!(closest("juntion", ["name", "junction", "kind"]), Some("junction".into()));
        assert_eq!(closest("platfrom", ["base", "platform"]), Some("platform".into()));
        assert_eq!(closest("ICMS", ["cb", "icms"]), Some("icms".into()));
    }
}
