//! Inputs for a decoder: a real file of its format (a seed) changed the ways that break parsers
//! (bits flipped, sizes and counts set to edge values, bytes cut, repeated or spliced from another
//! seed; in text formats, numbers replaced by extreme ones and lines dropped or repeated). Input
//! `k` of a run is a pure function of the run's seed and `k`, so any input a worker died on is
//! made again by its index alone.

/// SplitMix64: small, fast and good enough to pick mutations.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    fn chance(&mut self, one_in: u64) -> bool {
        self.next_u64().is_multiple_of(one_in)
    }
}

/// Integers that sit on the edges parsers get wrong: zero, one, sign bits, the largest values.
const EDGE_INTEGERS: [u64; 12] =
    [0, 1, 0x7f, 0xff, 0x7fff, 0xffff, 0x7fff_ffff, 0xffff_ffff, 0x8000_0000, 0x7fff_ffff_ffff_ffff, 0xffff_ffff_ffff_ffff, 0x1_0000_0000];

/// Numbers as text that break parsers of text formats.
const EDGE_NUMBERS: [&str; 14] = [
    "0",
    "-1",
    "1e308",
    "-1e308",
    "NaN",
    "inf",
    "100000",
    "4294967296",
    "18446744073709551616",
    "99999999999999999999999",
    "1e-320",
    "",
    "0.0000001",
    "65535",
];

/// Input `index` of a run: seed `index % seeds.len()` through 1 to 8 mutations.
pub fn input(run_seed: u64, index: u64, seeds: &[Vec<u8>]) -> Vec<u8> {
    let mut rng = Rng::new(run_seed ^ index.wrapping_mul(0xd1b5_4a32_d192_ed03));
    let mut data = seeds[(index % seeds.len() as u64) as usize].clone();
    let text = looks_like_text(&data);
    for _ in 0..1 + rng.below(8) {
        if text && rng.chance(2) {
            mutate_text(&mut rng, &mut data, seeds);
        } else {
            mutate_bytes(&mut rng, &mut data, seeds);
        }
    }
    data
}

fn looks_like_text(data: &[u8]) -> bool {
    let head = &data[..data.len().min(512)];
    !head.is_empty() && head.iter().all(|&b| b == b'\n' || b == b'\r' || b == b'\t' || (0x20..0x7f).contains(&b))
}

fn mutate_bytes(rng: &mut Rng, data: &mut Vec<u8>, seeds: &[Vec<u8>]) {
    let n = data.len();
    match rng.below(9) {
        // Flip a bit.
        0 if n > 0 => {
            let at = rng.below(n);
            data[at] ^= 1 << rng.below(8);
        }
        // A byte set to an edge value.
        1 if n > 0 => {
            let at = rng.below(n);
            data[at] = [0u8, 1, 0x7f, 0x80, 0xff][rng.below(5)];
        }
        // A 2-, 4- or 8-byte field (little or big endian) set to an edge integer, maybe off by one:
        // lengths, counts and offsets.
        2 | 3 if n > 0 => {
            let width = [2usize, 4, 8][rng.below(3)].min(n);
            let at = rng.below(n - width + 1);
            let mut v = EDGE_INTEGERS[rng.below(EDGE_INTEGERS.len())];
            if rng.chance(3) {
                v = v.wrapping_add(rng.below(3) as u64).wrapping_sub(1);
            }
            let bytes = if rng.chance(2) { v.to_le_bytes() } else { v.to_be_bytes() };
            let bytes = if rng.chance(2) { &bytes[..width] } else { &bytes[8 - width..] };
            data[at..at + width].copy_from_slice(bytes);
        }
        // Cut the end off.
        4 if n > 0 => data.truncate(rng.below(n)),
        // Remove a span.
        5 if n > 1 => {
            let at = rng.below(n);
            let len = 1 + rng.below((n - at).min(256));
            data.drain(at..at + len);
        }
        // Repeat a span.
        6 if n > 0 => {
            let at = rng.below(n);
            let len = 1 + rng.below((n - at).min(256));
            let span = data[at..at + len].to_vec();
            let to = rng.below(n + 1);
            data.splice(to..to, span);
        }
        // Random bytes inserted.
        7 => {
            let to = rng.below(n + 1);
            let len = 1 + rng.below(16);
            let span: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
            data.splice(to..to, span);
        }
        // A span of another seed put in place of one of this input.
        _ => {
            let other = &seeds[rng.below(seeds.len())];
            if other.is_empty() || n == 0 {
                return;
            }
            let from = rng.below(other.len());
            let len = 1 + rng.below((other.len() - from).min(512));
            let at = rng.below(n);
            let end = (at + len).min(n);
            data.splice(at..end, other[from..from + len].iter().copied());
        }
    }
}

fn mutate_text(rng: &mut Rng, data: &mut Vec<u8>, seeds: &[Vec<u8>]) {
    // The spans of digits (with a sign, point and exponent) and the lines.
    let numbers: Vec<(usize, usize)> = spans(data, |b| b.is_ascii_digit() || b == b'.' || b == b'-' || b == b'e' || b == b'+');
    let lines: Vec<(usize, usize)> = line_spans(data);
    match rng.below(5) {
        0 | 1 if !numbers.is_empty() => {
            let (a, b) = numbers[rng.below(numbers.len())];
            let edge = EDGE_NUMBERS[rng.below(EDGE_NUMBERS.len())];
            data.splice(a..b, edge.bytes());
        }
        2 if !lines.is_empty() => {
            let (a, b) = lines[rng.below(lines.len())];
            data.drain(a..b);
        }
        3 if !lines.is_empty() => {
            let (a, b) = lines[rng.below(lines.len())];
            let line = data[a..b].to_vec();
            let (to, _) = lines[rng.below(lines.len())];
            data.splice(to..to, line);
        }
        _ => mutate_bytes(rng, data, seeds),
    }
}

fn spans(data: &[u8], inside: impl Fn(u8) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &b) in data.iter().enumerate() {
        match (inside(b), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, data.len()));
    }
    out
}

fn line_spans(data: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, &b) in data.iter().enumerate() {
        if b == b'\n' {
            out.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < data.len() {
        out.push((start, data.len()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_input_is_made_again_from_its_index_and_inputs_differ() {
        let seeds = vec![b"DimSize = 10 20 30\nElementType = MET_UCHAR\n".to_vec(), vec![0u8, 1, 2, 3, 4, 5, 6, 7, 8, 9]];
        let a: Vec<Vec<u8>> = (0..200).map(|k| input(7, k, &seeds)).collect();
        let b: Vec<Vec<u8>> = (0..200).map(|k| input(7, k, &seeds)).collect();
        assert_eq!(a, b);
        let distinct: std::collections::HashSet<&Vec<u8>> = a.iter().collect();
        assert!(distinct.len() > 150, "{} distinct of 200", distinct.len());
        assert!(a.iter().any(|x| x.windows(5).any(|w| w == b"1e308" || w == b"10000")), "a number made extreme");
    }
}
