//! The readers never panic: mutated copies of a real AT2 file (deleted, inserted, replaced bytes,
//! truncations) parse or fail with an error naming the source, never a panic or a non-finite sample.

use std::path::PathBuf;

use isobridge_env::ground::MAX_DURATION_S;
use isobridge_env::records::{parse_at2, parse_table, DEFAULT_MAX_PGA_G};

/// A small deterministic generator (SplitMix64) so the mutations are the same on every run.
struct Mix(u64);
impl Mix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn sample_text() -> String {
    let dir = std::env::var_os("ISOBRIDGE_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"));
    let text = std::fs::read_to_string(dir.join("ground_motions/RSN77_SFERN_PUL164.AT2")).expect("shared record");
    // The header and the first 40 lines keep each mutation fast; NPTS is rewritten to match.
    let lines: Vec<&str> = text.lines().collect();
    let body = &lines[4..44];
    let n: usize = body.iter().map(|l| l.split_whitespace().count()).sum();
    format!("{}\n{}\n{}\nNPTS= {n}, DT= .0100 SEC\n{}\n", lines[0], lines[1], lines[2], body.join("\n"))
}

const JUNK: &[&str] = &["", " ", "\n", "x", "-", ".", "E", "e+", "NaN", "inf", "1e999", ",", "NPTS=", "DT=", "\u{feff}", "\r\n", "1.0D+00", "é"];

fn mutate(base: &str, rng: &mut Mix) -> String {
    let mut s: Vec<char> = base.chars().collect();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(s.len() + 1);
        match rng.below(4) {
            0 if !s.is_empty() => {
                let end = (at + 1 + rng.below(20)).min(s.len());
                s.drain(at.min(end)..end);
            }
            1 => {
                let junk: Vec<char> = JUNK[rng.below(JUNK.len())].chars().collect();
                s.splice(at..at, junk);
            }
            2 => s.truncate(at),
            _ if at < s.len() => s[at] = JUNK[rng.below(JUNK.len())].chars().next().unwrap_or('#'),
            _ => {}
        }
    }
    s.into_iter().collect()
}

/// What an accepted record must be: finite samples within the bound, a sane step and length.
fn check_motion(m: &isobridge_env::GroundMotion) {
    assert!(m.accel.iter().all(|a| a.is_finite()) && m.dt > 0.0);
    assert!(m.pga() <= DEFAULT_MAX_PGA_G * 9.80665 && m.duration() <= MAX_DURATION_S);
}

/// What a refusal must be: one short line naming the source.
fn check_error(e: &str, source: &str) {
    assert!(e.starts_with(source), "{e}");
    assert!(!e.contains('\n') && e.len() < 400, "{e}");
}

/// Header fields set to extremes: every one parses or is refused on its line, quickly.
#[test]
fn extreme_header_fields_are_refused_cleanly() {
    let base = sample_text();
    let n = base.lines().skip(4).map(|l| l.split_whitespace().count()).sum::<usize>();
    let values = ["0", "-1", "1", "nan", "inf", "-inf", "1e20", "1e300", "1e-300", "2.5", "18446744073709551616", "", "0x10", "1,0"];
    let units = ["G", "CM/SEC/SEC", "CM/S^2", "M/S/S", "GAL", "CM/S", "CM", "XYZ", ""];
    let mut cases = 0;
    for npts in values.iter().copied().chain([n.to_string().as_str()]) {
        for dt in values.iter().copied().chain([".0100"]) {
            for u in units {
                let mut lines: Vec<String> = base.lines().map(str::to_string).collect();
                lines[2] = format!("ACCELERATION TIME SERIES IN UNITS OF {u}");
                lines[3] = format!("NPTS= {npts}, DT= {dt} SEC");
                let text = lines.join("\n");
                match parse_at2(&text, "crafted.AT2", DEFAULT_MAX_PGA_G) {
                    Ok(m) => check_motion(&m),
                    Err(e) => check_error(&e.to_string(), "crafted.AT2"),
                }
                cases += 1;
            }
        }
    }
    assert!(cases > 1000);
}

#[test]
fn mutated_at2_never_panics() {
    let base = sample_text();
    assert!(parse_at2(&base, "base", DEFAULT_MAX_PGA_G).is_ok());
    let mut rng = Mix(2026);
    let (mut ok, mut err) = (0, 0);
    for _ in 0..3000 {
        let text = mutate(&base, &mut rng);
        match parse_at2(&text, "mutant.AT2", DEFAULT_MAX_PGA_G) {
            Ok(m) => {
                check_motion(&m);
                ok += 1;
            }
            Err(e) => {
                check_error(&e.to_string(), "mutant.AT2");
                err += 1;
            }
        }
    }
    assert!(ok > 0 && err > 0, "ok {ok} err {err}");
}

#[test]
fn mutated_tables_never_panic() {
    let base: String = (0..50).map(|i| format!("{:.2},{:.5}\n", i as f64 * 0.01, (i as f64 * 0.3).sin())).collect();
    let mut rng = Mix(7);
    for _ in 0..3000 {
        let text = mutate(&base, &mut rng);
        for dt in [None, Some(0.01)] {
            match parse_table(&text, "mutant.csv", dt, 9.80665, DEFAULT_MAX_PGA_G) {
                Ok(m) => check_motion(&m),
                Err(e) => check_error(&e.to_string(), "mutant.csv"),
            }
        }
    }
}
