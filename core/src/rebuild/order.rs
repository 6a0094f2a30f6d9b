//! Display order from picture order counts: each access unit's place in
//! time, so B-frames are shown in their order and a frame lost from the data
//! leaves its place empty.

/// A picture's place in display order: the coded video sequence it belongs
/// to (counted up at each picture order count reset: an H.264 IDR, an HEVC
/// IDR or BLA, the first picture) and its picture order count in it.
pub type OrderKey = (usize, i64);

/// The picture order count's most significant part, from its least
/// significant bits and the previous reference's (H.264 8.2.1.1, HEVC 8.3.1,
/// the same rule): a wrap of the lsb counts one cycle up or down.
pub fn order_count_msb(lsb: i64, prev: (i64, i64), max_lsb: i64) -> i64 {
    let (prev_msb, prev_lsb) = prev;
    if lsb < prev_lsb && prev_lsb - lsb >= max_lsb / 2 {
        prev_msb + max_lsb
    } else if lsb > prev_lsb && lsb - prev_lsb > max_lsb / 2 {
        prev_msb - max_lsb
    } else {
        prev_msb
    }
}

/// Each access unit's place in display order (given in decode order),
/// counted in frame periods from the first frame shown. The step between
/// frames shown one after another is the smallest picture order count
/// difference seen, when every difference is a whole number of it; a
/// larger difference inside a sequence is a frame lost from the data, and
/// its place is left empty, so every later frame keeps its time.
pub fn display_slots(keys: &[OrderKey]) -> Vec<usize> {
    let mut sorted: Vec<(usize, i64, usize)> = keys
        .iter()
        .enumerate()
        .map(|(decode, &(sequence, poc))| (sequence, poc, decode))
        .collect();
    sorted.sort_unstable();
    let steps: Vec<i64> = sorted
        .windows(2)
        .filter(|w| w[0].0 == w[1].0)
        .map(|w| w[1].1 - w[0].1)
        .collect();
    let step = steps.iter().copied().filter(|d| *d > 0).min().unwrap_or(1);
    let regular = steps.iter().all(|d| *d > 0 && d % step == 0);
    let mut slots = vec![0; keys.len()];
    let mut slot = 0usize;
    for (k, &(sequence, poc, decode)) in sorted.iter().enumerate() {
        if k > 0 {
            let (before_sequence, before_poc, _) = sorted[k - 1];
            let gap = if regular && before_sequence == sequence {
                usize::try_from((poc - before_poc) / step)
                    .unwrap_or(1)
                    .max(1)
            } else {
                1
            };
            slot = slot.saturating_add(gap);
        }
        slots[decode] = slot;
    }
    slots
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn b_frames_are_put_in_order_and_a_lost_one_leaves_its_place() {
        // I0 P4 B2 b1 b3 (decode order), picture order counts in steps of 2.
        let keys = [(1, 0), (1, 8), (1, 4), (1, 2), (1, 6)];
        assert_eq!(display_slots(&keys), vec![0, 4, 2, 1, 3]);
        // b1 lost: its place stays empty.
        let keys = [(1, 0), (1, 8), (1, 4), (1, 6)];
        assert_eq!(display_slots(&keys), vec![0, 4, 2, 3]);
        // A new sequence follows the last frame of the one before it.
        let keys = [(1, 0), (1, 2), (2, 0), (2, -2)];
        assert_eq!(display_slots(&keys), vec![0, 1, 3, 2]);
    }

    #[test]
    fn the_msb_follows_a_wrap_both_ways() {
        assert_eq!(order_count_msb(2, (0, 250), 256), 256);
        assert_eq!(order_count_msb(250, (256, 2), 256), 0);
        assert_eq!(order_count_msb(10, (0, 8), 256), 0);
    }
}
