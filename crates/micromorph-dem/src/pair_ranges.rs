//! The narrow phase's split of the work between threads: contiguous blocks of grains, each with
//! the pairs whose first grain lies in it.
//!
//! The pair list is sorted by (first grain, second grain), so a block of grains owns a
//! contiguous run of pairs. A task that owns a block adds every pair force to both grains'
//! loads as soon as the pair is solved, except for *crossing* pairs, whose second grain lies in
//! a later block: those are solved first, in their own parallel pass, and each side adds
//! their stored result. In every grain's own pair order (its CSR adjacency), the pairs coming
//! in from earlier blocks come first and its pairs going out to later blocks come last, so
//! each grain's load is summed in the same order for any split: the same bits for any thread
//! count. The split balances the pairs each task solves itself (its crossing pairs excluded),
//! and the list of crossing pairs it returns is what the shared pass walks; the engine keeps
//! both until the pair list changes.

use std::ops::Range;

/// One task's share of the narrow phase: a block of grains and the pairs whose first grain
/// lies in it (indices into the sorted pair list).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct PairRange {
    /// Grain indices of the block.
    pub grains: Range<usize>,
    /// Pair indices whose first grain lies in `grains`.
    pub pairs: Range<usize>,
}

impl PairRange {
    /// True when pair `(i, j)` of this range crosses into a later block.
    #[inline]
    pub fn crosses(&self, pair: (u32, u32)) -> bool {
        pair.1 as usize >= self.grains.end
    }
}

/// Splits `n` grains and their sorted `pairs` into at most `parts` contiguous ranges with about
/// equal numbers of pairs, each starting where the first grain changes. Together the ranges
/// cover `0..n` and every pair, in order.
pub(crate) fn split(pairs: &[(u32, u32)], n: usize, parts: usize) -> Vec<PairRange> {
    let parts = parts.max(1);
    split_near(pairs, n, (1..parts).map(|t| t * pairs.len() / parts))
}

/// [`split`] with the work of each task balanced instead of its pairs, and the crossing pairs
/// of the split ([`crossing_pairs`]). A task skips its crossing pairs, which the shared pass
/// before it solves, so a range with `c` of them is given about `c` more pairs: every task
/// then solves about `(pairs − crossing) / parts` of its own.
pub(crate) fn balanced_split(
    pairs: &[(u32, u32)],
    n: usize,
    parts: usize,
) -> (Vec<PairRange>, Vec<u32>) {
    let even = split(pairs, n, parts);
    let crossing = crossing_pairs(&even, pairs);
    if crossing.is_empty() {
        return (even, crossing);
    }
    // The crossing pairs of each range of the even split: an estimate of those of the new one
    // (moving a cut by a few grains changes them little).
    let mut before = vec![0usize; even.len() + 1];
    for (t, r) in even.iter().enumerate() {
        let inside = crossing.partition_point(|&p| (p as usize) < r.pairs.end);
        before[t + 1] = inside;
    }
    let own = pairs.len() - crossing.len();
    let count = even.len();
    let balanced = split_near(pairs, n, (1..count).map(|t| t * own / count + before[t]));
    let crossing = crossing_pairs(&balanced, pairs);
    (balanced, crossing)
}

/// The ranges that start at the first grains of the pairs at the ascending indices `cuts`
/// (cuts past the end, or within the last range's first grain, are dropped).
fn split_near(
    pairs: &[(u32, u32)],
    n: usize,
    cuts: impl IntoIterator<Item = usize>,
) -> Vec<PairRange> {
    let mut bounds = vec![0usize];
    for cut in cuts {
        let Some(&(g, _)) = pairs.get(cut) else {
            break;
        };
        let g = g as usize;
        if g > *bounds.last().unwrap_or(&0) {
            bounds.push(g);
        }
    }
    bounds.push(n);
    let first_pair = |g: usize| pairs.partition_point(|&(i, _)| (i as usize) < g);
    bounds
        .windows(2)
        .map(|w| PairRange {
            grains: w[0]..w[1],
            pairs: first_pair(w[0])..first_pair(w[1]),
        })
        .collect()
}

/// The indices of every range's crossing pairs, ascending. Sorted pairs put them at the end of
/// their range (their first grain is among its last), interleaved with pairs that stay inside.
/// Found once per pair list and thread count (the engine keeps the list), not per step.
pub(crate) fn crossing_pairs(ranges: &[PairRange], pairs: &[(u32, u32)]) -> Vec<u32> {
    // The last block has no later block to cross into (on one thread it is the only one).
    let with_later = ranges.len().saturating_sub(1);
    ranges
        .iter()
        .take(with_later)
        .flat_map(|r| r.pairs.clone().filter(|&p| r.crosses(pairs[p])))
        .map(|p| p as u32)
        .collect()
}

/// `len` items cut for `parts` workers: up to `parts` consecutive pieces of about equal length,
/// at least 64 items each (fewer pieces when there is less work); none when `len` is 0.
pub(crate) fn pieces(len: usize, parts: usize) -> Vec<Range<usize>> {
    let count = if len == 0 {
        0
    } else {
        parts.clamp(1, (len / 64).max(1))
    };
    (0..count)
        .map(|k| k * len / count..(k + 1) * len / count)
        .collect()
}

/// The disjoint sub-slices of `slice` at the ordered, non-overlapping index spans `spans`.
pub(crate) fn split_spans<T>(
    mut slice: &mut [T],
    spans: impl IntoIterator<Item = Range<usize>>,
) -> Vec<&mut [T]> {
    let mut offset = 0;
    let mut out = Vec::new();
    for span in spans {
        let rest = std::mem::take(&mut slice)
            .split_at_mut(span.start - offset)
            .1;
        let (piece, rest) = rest.split_at_mut(span.len());
        out.push(piece);
        slice = rest;
        offset = span.end;
    }
    out
}

/// [`split_spans`] when `on`, else one `None` per span (a buffer that is not written this step).
pub(crate) fn split_spans_if<T>(
    on: bool,
    slice: &mut [T],
    spans: impl IntoIterator<Item = Range<usize>>,
) -> Vec<Option<&mut [T]>> {
    if on {
        split_spans(slice, spans).into_iter().map(Some).collect()
    } else {
        spans.into_iter().map(|_| None).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every split covers the grains and the pairs once, in order, and gives each range
    /// exactly the pairs whose first grain it holds; the crossing list holds their crossing pairs.
    #[test]
    fn ranges_cover_grains_and_pairs_in_order() {
        // Sorted pairs of 50 grains with uneven degrees (grain 7 has many partners).
        let mut pairs = Vec::new();
        for i in 0..50u32 {
            let degree = if i == 7 { 30 } else { i % 4 };
            for d in 1..=degree {
                let j = i + d;
                if j < 50 {
                    pairs.push((i, j));
                }
            }
        }
        for parts in [1, 2, 3, 5, 16, 200] {
            let ranges = split(&pairs, 50, parts);
            assert!(ranges.len() <= parts.max(1), "{parts}");
            assert_eq!(ranges[0].grains.start, 0);
            assert_eq!(ranges[0].pairs.start, 0);
            assert_eq!(ranges.last().unwrap().grains.end, 50);
            assert_eq!(ranges.last().unwrap().pairs.end, pairs.len());
            for w in ranges.windows(2) {
                assert_eq!(w[0].grains.end, w[1].grains.start);
                assert_eq!(w[0].pairs.end, w[1].pairs.start);
                assert!(!w[1].grains.is_empty());
            }
            for r in &ranges {
                for (p, &(i, j)) in pairs.iter().enumerate() {
                    assert_eq!(r.pairs.contains(&p), r.grains.contains(&(i as usize)));
                    if r.pairs.contains(&p) {
                        assert_eq!(r.crosses((i, j)), j as usize >= r.grains.end);
                    }
                }
            }
        }
        // The crossing list holds exactly the crossing pairs of every split, ascending.
        for parts in [1, 2, 3, 5] {
            let ranges = split(&pairs, 50, parts);
            let crossing = crossing_pairs(&ranges, &pairs);
            let expected: Vec<u32> = (0..pairs.len())
                .filter(|&p| {
                    let t = ranges.iter().position(|r| r.pairs.contains(&p)).unwrap();
                    ranges[t].crosses(pairs[p])
                })
                .map(|p| p as u32)
                .collect();
            assert_eq!(crossing, expected, "{parts} parts");
            assert_eq!(crossing.is_empty(), parts == 1);
        }
        // Two parts balance the pairs to within one grain's degree.
        let two = split(&pairs, 50, 2);
        let (a, b) = (two[0].pairs.len(), two[1].pairs.len());
        assert!(a.abs_diff(b) <= 2 * 30, "{a} {b}");
        // No pairs, no grains: one range, empty or whole.
        assert_eq!(
            split(&[], 10, 4),
            vec![PairRange {
                grains: 0..10,
                pairs: 0..0
            }]
        );
        assert_eq!(
            split(&[], 0, 2),
            vec![PairRange {
                grains: 0..0,
                pairs: 0..0
            }]
        );
    }

    /// A chain whose grains each pair with the next 12: the balanced split covers everything
    /// like the even one, and leaves its tasks' own pairs (those they solve, crossing pairs
    /// excluded) closer to equal, within one grain's degree.
    #[test]
    fn the_balanced_split_evens_the_pairs_each_task_solves() {
        let n = 400u32;
        let pairs: Vec<(u32, u32)> = (0..n)
            .flat_map(|i| (i + 1..(i + 13).min(n)).map(move |j| (i, j)))
            .collect();
        let own = |ranges: &[PairRange]| -> Vec<usize> {
            ranges
                .iter()
                .map(|r| r.pairs.clone().filter(|&p| !r.crosses(pairs[p])).count())
                .collect()
        };
        for parts in [2, 3, 5] {
            let (ranges, crossing) = balanced_split(&pairs, n as usize, parts);
            assert_eq!(ranges.len(), parts);
            assert_eq!(ranges[0].pairs.start, 0);
            assert_eq!(ranges.last().unwrap().pairs.end, pairs.len());
            for w in ranges.windows(2) {
                assert_eq!(w[0].grains.end, w[1].grains.start);
                assert_eq!(w[0].pairs.end, w[1].pairs.start);
            }
            assert_eq!(crossing, crossing_pairs(&ranges, &pairs));
            let spread = |v: Vec<usize>| v.iter().max().unwrap() - v.iter().min().unwrap();
            let (even, balanced) = (
                spread(own(&split(&pairs, n as usize, parts))),
                spread(own(&ranges)),
            );
            assert!(
                balanced <= 12,
                "{parts} parts: own pairs spread by {balanced}"
            );
            assert!(
                even > 2 * balanced,
                "{parts} parts: {even} against {balanced}"
            );
        }
        // One part: nothing crosses, the split is the even one.
        let (one, crossing) = balanced_split(&pairs, n as usize, 1);
        assert_eq!(one, split(&pairs, n as usize, 1));
        assert!(crossing.is_empty());
    }

    /// The pieces cover the items once, in order, balanced to one item, none shorter than 64
    /// unless there is only one.
    #[test]
    fn pieces_cover_the_items_evenly() {
        for len in [0, 1, 63, 64, 65, 127, 128, 1000, 3015] {
            for parts in [1, 2, 3, 8] {
                let p = pieces(len, parts);
                assert!(p.len() <= parts, "{len} {parts}");
                assert_eq!(p.is_empty(), len == 0);
                let mut next = 0;
                for r in &p {
                    assert_eq!(r.start, next);
                    assert!(r.len() >= 64 || p.len() == 1, "{len} {parts}: {r:?}");
                    next = r.end;
                }
                assert_eq!(next, len);
                let (lo, hi) = (
                    p.iter().map(|r| r.len()).min(),
                    p.iter().map(|r| r.len()).max(),
                );
                if let (Some(lo), Some(hi)) = (lo, hi) {
                    assert!(hi - lo <= 1, "{len} {parts}");
                }
            }
        }
    }

    #[test]
    fn sub_slices_are_the_spans() {
        let mut v: Vec<usize> = (0..20).collect();
        let pieces = split_spans(&mut v, [2..5, 5..6, 9..15, 19..20]);
        let got: Vec<Vec<usize>> = pieces.into_iter().map(|p| p.to_vec()).collect();
        assert_eq!(
            got,
            vec![vec![2, 3, 4], vec![5], (9..15).collect(), vec![19]]
        );
    }
}
