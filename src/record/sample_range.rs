//! Sample ranges: the half-open intervals of the sample sequence a render or a merge of
//! renders holds, in the one text form the command line and the EXR header share:
//! `START..END`, several joined by commas.

/// Parses "START..END" or several such ranges separated by commas (end exclusive), as
/// `bounce:sample_range` holds them; returns them sorted and coalesced. Each range must be
/// non-empty and no two may overlap.
pub fn parse_sample_ranges(text: &str) -> Result<Vec<(u64, u64)>, String> {
    let mut ranges = Vec::new();
    for item in text.split(',') {
        let item = item.trim();
        let Some((start, end)) = item.split_once("..") else {
            return Err(format!("{item:?} is not a range START..END"));
        };
        let parse = |n: &str| {
            n.trim()
                .parse::<u64>()
                .map_err(|_| format!("{item:?} is not a range of whole numbers START..END"))
        };
        let (start, end) = (parse(start)?, parse(end)?);
        if start >= end {
            return Err(format!(
                "{item:?} is empty (its end must be above its start)"
            ));
        }
        ranges.push((start, end));
    }
    ranges.sort_unstable();
    for pair in ranges.windows(2) {
        if pair[1].0 < pair[0].1 {
            return Err(format!(
                "its ranges {}..{} and {}..{} overlap",
                pair[0].0, pair[0].1, pair[1].0, pair[1].1
            ));
        }
    }
    Ok(coalesce(ranges.into_iter()))
}

/// Parses the one range a single render takes, "START..END", into (start, count): the form
/// above, limited to one range whose end fits the 32-bit sample index.
pub fn parse_sample_range(text: &str) -> Result<(u32, u32), String> {
    match parse_sample_ranges(text)?.as_slice() {
        [(start, end)] if text.split(',').count() == 1 => {
            let end = u32::try_from(*end)
                .map_err(|_| format!("{text:?} ends past the last sample index {}", u32::MAX))?;
            let start = *start as u32;
            Ok((start, end - start))
        }
        _ => Err(format!(
            "{text:?} is more than one range; give one START..END"
        )),
    }
}

/// "0..32,64..96": the form [`parse_sample_ranges`] reads.
pub fn format_sample_ranges(ranges: &[(u64, u64)]) -> String {
    ranges
        .iter()
        .map(|(start, end)| format!("{start}..{end}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// Sorted ranges with each run of adjacent ones joined into one.
pub fn coalesce(sorted: impl Iterator<Item = (u64, u64)>) -> Vec<(u64, u64)> {
    let mut out: Vec<(u64, u64)> = Vec::new();
    for (start, end) in sorted {
        match out.last_mut() {
            Some(last) if last.1 == start => last.1 = end,
            _ => out.push((start, end)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_range_is_a_start_and_a_count() {
        assert_eq!(parse_sample_range("0..32"), Ok((0, 32)));
        assert_eq!(parse_sample_range("32..64"), Ok((32, 32)));
        assert_eq!(parse_sample_range(" 8 .. 9 "), Ok((8, 1)));
        for bad in ["5..5", "7", "9..3", "0..32,32..64", "a..b", "0..4294967296"] {
            assert!(parse_sample_range(bad).is_err(), "{bad:?}");
        }
        assert_eq!(parse_sample_range("0..4294967295"), Ok((0, u32::MAX)));
    }

    #[test]
    fn ranges_are_unioned_sorted_and_coalesced() {
        assert_eq!(parse_sample_ranges("0..32").unwrap(), [(0, 32)]);
        assert_eq!(
            parse_sample_ranges("64..96,0..32").unwrap(),
            [(0, 32), (64, 96)]
        );
        assert_eq!(parse_sample_ranges("0..32,32..64").unwrap(), [(0, 64)]);
        assert_eq!(format_sample_ranges(&[(0, 32), (64, 96)]), "0..32,64..96");
        for bad in [
            "",
            "0..",
            "..4",
            "a..b",
            "8..8",
            "9..3",
            "0..4,2..6",
            "0..32,16..48",
            "0-4",
            "-1..4",
        ] {
            assert!(parse_sample_ranges(bad).is_err(), "{bad:?}");
        }
    }
}
