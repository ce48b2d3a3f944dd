//! The record files' readers: PEER AT2 and CSV / text tables, into a [`GroundMotion`]. An AT2 file
//! is read in the units its header states (g when it states none, the PEER convention), a table in
//! the unit the caller gives.
//!
//! What is refused, and why (every error names the file, and the line where there is one):
//! a time step outside [`MIN_DT_S`, `MAX_DT_S`] or a record longer than [`MAX_DURATION_S`] (no
//! seismograph samples so; a crafted header would otherwise run for ever), a header promising more
//! values than the file holds (it would be allocated first), units that are not an acceleration,
//! and a peak above the reader's bound (5 g by default: the largest accelerations ever recorded are
//! about 4 g, so a larger one almost always means wrong units).

use std::path::Path;

use crate::ground::{err, GroundMotion, MotionError, MAX_DT_S, MAX_DURATION_S, MIN_DT_S};
use crate::units::{show as num, G, INCH};

/// The readers' default bound on the peak acceleration, g.
pub const DEFAULT_MAX_PGA_G: f64 = 5.0;

/// Parse a Fortran-style real (`.123E-03`, `1.0D+00`).
fn parse_real(tok: &str) -> Option<f64> {
    let t = tok.trim_end_matches(',');
    let v = t.parse::<f64>().ok().or_else(|| t.replace(['D', 'd'], "E").parse::<f64>().ok())?;
    v.is_finite().then_some(v)
}

/// A header count or step as written: a whole number of points, a positive finite step.
fn header_npts(tok: &str) -> Result<usize, String> {
    let t = tok.trim_end_matches(',');
    match t.parse::<u64>() {
        Ok(n) => usize::try_from(n).map_err(|_| format!("NPTS = {} is too large", shorten(t))),
        Err(_) => match t.parse::<f64>() {
            Ok(v) if v.is_finite() && v >= 0.0 && v.fract() == 0.0 => Ok(if v < usize::MAX as f64 { v as usize } else { usize::MAX }),
            _ => Err(format!("NPTS = `{}` must be a whole number of points", shorten(t))),
        },
    }
}

fn header_dt(tok: &str) -> Result<f64, String> {
    let t = tok.trim_end_matches(',');
    let v = t.parse::<f64>().ok().or_else(|| t.replace(['D', 'd'], "E").parse::<f64>().ok());
    match v {
        Some(d) if d.is_finite() && d > 0.0 => Ok(d),
        _ => Err(format!("DT = `{}` must be a finite number of seconds > 0", shorten(t))),
    }
}

/// Read the NPTS / DT header line of an AT2 file, in either PEER layout:
/// `NPTS=   4172, DT=   .0100 SEC` (NGA-West2) or `4096    0.0100    NPTS, DT` (older).
/// `None`: not a header line; `Some(Err)`: a header line whose values are wrong, and why.
fn parse_at2_header(line: &str) -> Option<Result<(usize, f64), String>> {
    let upper = line.to_ascii_uppercase();
    if upper.contains("NPTS=") || upper.contains("NPTS =") {
        let after = |key: &str| -> Option<&str> {
            let k = upper.find(key)?;
            let rest = &line[k + key.len()..];
            let rest = rest.trim_start_matches([' ', '=']);
            rest.split(|c: char| c == ',' || c.is_whitespace()).find(|s| !s.is_empty())
        };
        let npts = after("NPTS").ok_or_else(|| "NPTS has no value".to_string()).and_then(header_npts);
        let dt = after("DT").ok_or_else(|| "no DT on the NPTS line".to_string()).and_then(header_dt);
        return Some(npts.and_then(|n| dt.map(|d| (n, d))));
    }
    let nums: Vec<&str> = line.split(|c: char| c == ',' || c.is_whitespace()).filter(|s| !s.is_empty()).collect();
    if nums.len() == 4 && nums[2].eq_ignore_ascii_case("NPTS") && nums[3].eq_ignore_ascii_case("DT") {
        return Some(header_npts(nums[0]).and_then(|n| header_dt(nums[1]).map(|d| (n, d))));
    }
    None
}

/// Split text into lines at `\n`, `\r\n` or (old Mac files) a lone `\r`.
fn split_lines(text: &str) -> Vec<&str> {
    if text.contains('\n') {
        text.lines().collect()
    } else {
        text.split('\r').collect()
    }
}

/// An acceleration unit as stated in a header (`G`, `CM/SEC/SEC`, `CM/S^2`, `GAL`, `M/S2`, ...):
/// its size in m/s^2, or why it is refused.
fn accel_unit(stated: &str) -> Result<f64, String> {
    let u = stated.trim().trim_end_matches(['.', ',', ';', ')']).to_ascii_uppercase();
    let canon = u.replace("SEC", "S").replace("**2", "2").replace("^2", "2").replace("/S2", "/S/S").replace("S-2", "/S/S");
    let canon = canon.replace(' ', "");
    let length = |prefix: &str| match prefix {
        "M" => Some(1.0),
        "CM" => Some(0.01),
        "MM" => Some(0.001),
        "IN" => Some(INCH),
        "FT" => Some(0.3048),
        _ => None,
    };
    if canon == "G" || canon == "G'S" {
        return Ok(G);
    }
    if canon == "GAL" || canon == "GALS" {
        return Ok(0.01);
    }
    if let Some(p) = canon.strip_suffix("/S/S") {
        if let Some(f) = length(p) {
            return Ok(f);
        }
    }
    if let Some(p) = canon.strip_suffix("/S") {
        if length(p).is_some() {
            return Err(format!("not an acceleration record: units `{}` are a velocity", shorten(stated.trim())));
        }
    }
    if length(&canon).is_some() {
        return Err(format!("not an acceleration record: units `{}` are a displacement", shorten(stated.trim())));
    }
    Err(format!("units `{}` not understood (g, cm/s^2 or gal, mm/s^2, m/s^2, in/s^2, ft/s^2)", shorten(stated.trim())))
}

/// The units a header line states, if it states any: after `UNITS OF`, `UNITS:` or `UNITS=`
/// (any spacing, any case), or a token that is an acceleration unit with a slash (`IN CM/SEC/SEC`)
/// or `GAL`. Spaces around slashes are dropped first (`CM / SEC / SEC`).
fn stated_units(line: &str) -> Option<String> {
    let mut l = line.to_ascii_uppercase();
    for pat in [" /", "/ "] {
        while l.contains(pat) {
            l = l.replace(pat, "/");
        }
    }
    let words: Vec<&str> = l.split_whitespace().collect();
    for (i, w) in words.iter().enumerate() {
        let (w, rest) = match w.split_once([':', '=']) {
            Some((a, b)) => (a, b),
            None => (*w, ""),
        };
        if w == "UNITS" || w == "UNIT" {
            if !rest.is_empty() {
                return Some(rest.to_string());
            }
            let next = words.get(i + 1).copied();
            let after = if matches!(next, Some("OF") | Some(":") | Some("=")) { words.get(i + 2) } else { words.get(i + 1) };
            return after.map(|s| s.trim_start_matches([':', '=']).to_string());
        }
    }
    words
        .iter()
        .map(|w| w.trim_matches(|c: char| "(),;.".contains(c)))
        .find(|w| (w.contains('/') && accel_unit(w).is_ok()) || *w == "GAL" || *w == "GALS")
        .map(str::to_string)
}

/// Refuse a record whose peak exceeds `max_pga_g`: almost always wrong units. `line_of` gives the
/// line of sample `i`, for the message.
fn check_pga(accel_m_s2: &[f64], source: &str, max_pga_g: f64, unit: &str, line_of: impl Fn(usize) -> usize) -> Result<(), MotionError> {
    if max_pga_g.is_nan() {
        return Err(err(source, 0, "the PGA bound max_pga_g is NaN"));
    }
    let (i, peak) = accel_m_s2.iter().enumerate().fold((0, 0.0_f64), |(bi, bp), (i, a)| if a.abs() > bp { (i, a.abs()) } else { (bi, bp) });
    if peak / G > max_pga_g {
        return Err(err(
            source,
            line_of(i),
            format!("peak acceleration {:.4} g (read as {unit}) exceeds the {max_pga_g} g bound: are the units right? (allow it with max_pga_g / --max-pga)", peak / G),
        ));
    }
    Ok(())
}

/// Parse the text of a PEER AT2 file in the units its header states (g if none). `source` names it
/// in errors. A peak above `max_pga_g` is refused ([`DEFAULT_MAX_PGA_G`]; `f64::INFINITY`: no bound).
pub fn parse_at2(text: &str, source: &str, max_pga_g: f64) -> Result<GroundMotion, MotionError> {
    let lines = split_lines(text.trim_start_matches('\u{feff}'));
    // The header is four lines; the fourth carries NPTS and DT. Accept it anywhere in the first ten.
    let (hline, header) = lines
        .iter()
        .take(10)
        .enumerate()
        .find_map(|(i, l)| parse_at2_header(l).map(|h| (i, h)))
        .ok_or_else(|| err(source, 4.min(lines.len().max(1)), "no NPTS/DT header found in the first 10 lines (expected `NPTS= n, DT= dt SEC` or `n dt NPTS, DT`)"))?;
    let (npts, dt) = header.map_err(|m| err(source, hline + 1, m))?;
    if npts == 0 {
        return Err(err(source, hline + 1, "NPTS = 0: the record is empty"));
    }
    if !(MIN_DT_S..=MAX_DT_S).contains(&dt) {
        return Err(err(source, hline + 1, format!("DT = {} s must be within [{MIN_DT_S}, {MAX_DT_S}] s", num(dt))));
    }
    // The units the header states (two lines that disagree are an error); refuse velocity and
    // displacement files.
    let mut unit = (G, "g (none stated)".to_string());
    let mut stated_at: Option<usize> = None;
    for (i, l) in lines.iter().enumerate().take(hline) {
        let u = l.to_ascii_uppercase();
        if let Some(stated) = stated_units(l) {
            let f = accel_unit(&stated).map_err(|m| err(source, i + 1, m))?;
            if let Some(j) = stated_at {
                if f != unit.0 {
                    return Err(err(source, i + 1, format!("units `{}` disagree with `{}` on line {}", shorten(&stated), shorten(&unit.1), j + 1)));
                }
            }
            unit = (f, stated);
            stated_at = Some(i);
        } else if u.contains("VELOCITY") || u.contains("DISPLACEMENT") {
            return Err(err(source, i + 1, format!("not an acceleration record (header says: {})", shorten(l.trim()))));
        }
    }
    // Every value takes at least one character and a separator: a header promising more than the
    // file can hold is refused before anything is allocated for it (a crafted NPTS must not abort).
    let room = text.len() / 2 + 1;
    if npts > room {
        return Err(err(source, hline + 1, format!("NPTS = {npts} is more values than the file's {} bytes can hold", text.len())));
    }
    if npts as f64 * dt > MAX_DURATION_S {
        return Err(err(source, hline + 1, format!("NPTS x DT = {} s: a record may be at most {MAX_DURATION_S} s long", num(npts as f64 * dt))));
    }
    let mut accel = Vec::with_capacity(npts);
    // The line each run of values starts on, for messages about a sample: (first sample, line).
    let mut starts: Vec<(usize, usize)> = Vec::new();
    for (i, line) in lines.iter().enumerate().skip(hline + 1) {
        if !line.trim().is_empty() {
            starts.push((accel.len(), i + 1));
        }
        for tok in line.split_whitespace() {
            let v = parse_real(tok).ok_or_else(|| err(source, i + 1, format!("`{}` is not a number", shorten(tok))))?;
            if accel.len() == npts {
                return Err(err(source, i + 1, format!("more values than NPTS = {npts}")));
            }
            accel.push(v * unit.0);
        }
    }
    if accel.len() < npts {
        return Err(err(source, lines.len(), format!("file ends after {} values; header says NPTS = {npts}", accel.len())));
    }
    let line_of = |k: usize| starts.iter().rev().find(|(s, _)| *s <= k).map_or(0, |(_, l)| *l);
    check_pga(&accel, source, max_pga_g, &unit.1, line_of)?;
    GroundMotion::new(source, dt, accel)
}

/// Read a PEER AT2 file; see [`parse_at2`].
pub fn read_at2(path: &Path, max_pga_g: f64) -> Result<GroundMotion, MotionError> {
    let source = path.display().to_string();
    let text = read_text(path, &source)?;
    parse_at2(&text, &source, max_pga_g)
}

/// The largest record file read, bytes (a 1 GB text record is over 10^8 samples).
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// A file's text, with errors that name it (a binary or non-UTF-8 file included). Only regular
/// files are read: a FIFO would block for ever, `/dev/zero` would fill memory.
fn read_text(path: &Path, source: &str) -> Result<String, MotionError> {
    let meta = std::fs::metadata(path).map_err(|e| err(source, 0, format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(err(source, 0, "not a regular file (a folder, device or pipe)"));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(err(source, 0, format!("{} bytes: larger than the {MAX_FILE_BYTES}-byte limit for a record file", meta.len())));
    }
    let bytes = std::fs::read(path).map_err(|e| err(source, 0, format!("cannot read: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        err(source, line, format!("not a text file (invalid UTF-8 at byte {at})"))
    })
}

/// A token as an error message shows it: whole if short, else its first characters.
fn shorten(tok: &str) -> String {
    const MAX: usize = 40;
    // Control characters (a NUL of a UTF-16 file, an escape sequence) are shown escaped, never raw.
    let shown: String = tok.chars().take(MAX).flat_map(|c| if c.is_control() { c.escape_default().collect::<Vec<_>>() } else { vec![c] }).collect();
    if tok.chars().count() <= MAX {
        shown
    } else {
        format!("{shown}... ({} characters)", tok.chars().count())
    }
}

/// Parse CSV / whitespace text: either `time, accel` per line, or one `accel` per line with `dt` given.
/// Blank lines and `#` comments are skipped, as is one header line at the top in which no token is a
/// number (a row with a number in it is data: a bad value there is an error naming it).
/// `accel_unit_m_s2` converts the file's unit to m/s^2 (G for files in g); a peak above `max_pga_g`
/// is refused (see [`parse_at2`]).
pub fn parse_table(text: &str, source: &str, dt: Option<f64>, accel_unit_m_s2: f64, max_pga_g: f64) -> Result<GroundMotion, MotionError> {
    if !(accel_unit_m_s2.is_finite() && accel_unit_m_s2 > 0.0) {
        return Err(err(source, 0, format!("acceleration unit {accel_unit_m_s2} m/s^2 must be a finite number > 0")));
    }
    let mut times = Vec::new();
    let mut accel = Vec::new();
    let mut data_lines = Vec::new();
    let mut columns: Option<usize> = None;
    let mut seen_data = false;
    // A UTF-8 byte-order mark would otherwise turn a first data line into a "header".
    for (i, raw) in split_lines(text.trim_start_matches('\u{feff}')).into_iter().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let toks: Vec<&str> = line.split(|c: char| c == ',' || c == ';' || c.is_whitespace()).filter(|s| !s.is_empty()).collect();
        let vals: Option<Vec<f64>> = toks.iter().map(|t| parse_real(t)).collect();
        let vals = match vals {
            Some(v) => v,
            // A header: one line, before any data, in which no token is a number. A row with a number
            // in it is data, and a bad value there is an error, not a header to drop.
            None if !seen_data && toks.iter().all(|t| parse_real(t).is_none()) => {
                seen_data = true;
                continue;
            }
            None => {
                let bad = toks.iter().find(|t| parse_real(t).is_none()).unwrap_or(&"");
                return Err(err(source, i + 1, format!("`{}` is not a (finite) number", shorten(bad))));
            }
        };
        seen_data = true;
        let n = *columns.get_or_insert(vals.len());
        if vals.len() != n {
            return Err(err(source, i + 1, format!("expected {n} column(s), found {}", vals.len())));
        }
        data_lines.push(i + 1);
        match (n, dt) {
            (1, Some(_)) => accel.push(vals[0]),
            (1, None) => return Err(err(source, i + 1, "one column of accelerations needs a time step (dt)")),
            (2, None) => {
                times.push((vals[0], i + 1));
                accel.push(vals[1]);
            }
            (2, Some(_)) => return Err(err(source, i + 1, "two columns (time, accel) given together with dt: give one or the other")),
            _ => return Err(err(source, i + 1, format!("expected 1 column (accel) or 2 (time, accel), found {n}"))),
        }
    }
    if accel.is_empty() {
        return Err(err(source, 0, "no data lines"));
    }
    let dt = match dt {
        Some(d) => d,
        None => {
            if times.len() < 2 {
                return Err(err(source, times.first().map_or(0, |t| t.1), "need at least two samples to infer the time step"));
            }
            let d = times[1].0 - times[0].0;
            if d.is_nan() || d <= 0.0 {
                return Err(err(source, times[1].1, format!("time must increase (step {d})")));
            }
            for w in times.windows(2) {
                let step = w[1].0 - w[0].0;
                if (step - d).abs() > 1e-6 * d.max(1e-9) + 1e-9 {
                    return Err(err(source, w[1].1, format!("time step {step} differs from the first step {d}: samples must be uniform")));
                }
            }
            if times[0].0.abs() > 1e-9 && (times[0].0 - d).abs() > 1e-9 {
                return Err(err(source, times[0].1, format!("first time {} must be 0 or one step ({d})", times[0].0)));
            }
            d
        }
    };
    let accel: Vec<f64> = accel.iter().map(|a| a * accel_unit_m_s2).collect();
    let unit = if accel_unit_m_s2 == G { "g".to_string() } else { format!("{accel_unit_m_s2} m/s^2") };
    check_pga(&accel, source, max_pga_g, &unit, |k| data_lines.get(k).copied().unwrap_or(0))?;
    GroundMotion::new(source, dt, accel)
}

/// Read a CSV / text record from a file; see [`parse_table`].
pub fn read_table(path: &Path, dt: Option<f64>, accel_unit_m_s2: f64, max_pga_g: f64) -> Result<GroundMotion, MotionError> {
    let source = path.display().to_string();
    let text = read_text(path, &source)?;
    parse_table(&text, &source, dt, accel_unit_m_s2, max_pga_g)
}

#[cfg(test)]
mod tests {
    use super::*;

    const NO_BOUND: f64 = f64::INFINITY;

    fn at2(units: &str, header: &str, body: &str) -> String {
        format!("PEER NGA STRONG MOTION DATABASE RECORD\nSOME EVENT\nACCELERATION TIME SERIES IN UNITS OF {units}\n{header}\n{body}\n")
    }

    #[test]
    fn at2_units_are_honoured() {
        let body = " 0.1 -0.2";
        for (u, f) in [("G", G), ("CM/SEC/SEC", 0.01), ("CM/S^2", 0.01), ("CM/S2", 0.01), ("GAL", 0.01), ("M/SEC/SEC", 1.0), ("MM/S/S", 0.001), ("IN/SEC/SEC", INCH)] {
            let m = parse_at2(&at2(u, "NPTS= 2, DT= 0.01 SEC", body), "u.AT2", NO_BOUND).unwrap();
            assert!((m.accel[1] - -0.2 * f).abs() < 1e-15, "{u}");
        }
        for (u, what) in [("CM/S", "velocity"), ("CM", "displacement"), ("FURLONGS", "not understood")] {
            let e = parse_at2(&at2(u, "NPTS= 2, DT= 0.01 SEC", body), "u.AT2", NO_BOUND).unwrap_err();
            assert_eq!(e.line, 3, "{e}");
            assert!(e.message.contains(what), "{e}");
        }
    }

    #[test]
    fn units_however_they_are_written() {
        let body = " 0.1 -0.2";
        let hdr = "NPTS= 2, DT= 0.01 SEC";
        for line3 in ["ACCELERATION IN UNITS  OF CM/S/S", "ACCELERATION UNITS=CM/S/S", "ACCELERATION IN CM/SEC/SEC", "ACCEL. (CM / SEC / SEC)", "units: gal", "UNITS OF cm/s^2."] {
            let text = format!("A\nB\n{line3}\n{hdr}\n{body}\n");
            let m = parse_at2(&text, "u.AT2", NO_BOUND).unwrap_or_else(|e| panic!("{line3}: {e}"));
            assert!((m.accel[1] - -0.002).abs() < 1e-15, "{line3}: {}", m.accel[1]);
        }
        // Two statements that disagree are an error on the second, naming the first.
        let text = format!("A\nUNITS OF G\nACCELERATION IN UNITS OF CM/S/S\n{hdr}\n{body}\n");
        let e = parse_at2(&text, "two.AT2", NO_BOUND).unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        assert!(e.message.contains("line 2"), "{e}");
        // A title with dates and slashes is not a unit.
        let text = format!("PEER\nSan Fernando 2/9/1971, Pacoima Dam, 164\nACCELERATION IN UNITS OF G\n{hdr}\n{body}\n");
        assert_eq!(parse_at2(&text, "t.AT2", NO_BOUND).unwrap().accel[1], -0.2 * G);
    }

    #[test]
    fn control_characters_are_never_echoed_raw() {
        let e = parse_table("0,1\u{0}\u{1b}[2J\n", "ctl.csv", None, G, NO_BOUND).unwrap_err().to_string();
        assert!(!e.chars().any(|c| c.is_control()), "{e:?}");
    }

    #[test]
    fn implausible_peaks_are_refused_unless_allowed() {
        // 450 cm/s^2 read as g was the bug: 450 g. In cm/s^2 it is 0.46 g and passes.
        let text = at2("CM/SEC/SEC", "NPTS= 3, DT= 0.01 SEC", " 100.0\n 450.0\n -20.0");
        assert!((parse_at2(&text, "cm.AT2", DEFAULT_MAX_PGA_G).unwrap().pga() - 4.5).abs() < 1e-12);
        let text = at2("G", "NPTS= 3, DT= 0.01 SEC", " 0.1\n 450.0\n -0.2");
        let e = parse_at2(&text, "g.AT2", DEFAULT_MAX_PGA_G).unwrap_err();
        assert_eq!(e.line, 6, "{e}");
        assert!(e.message.contains("450") && e.message.contains("units"), "{e}");
        assert!(parse_at2(&text, "g.AT2", 1000.0).is_ok());
        let e = parse_table("0,0.1\n0.01,980\n", "g.csv", None, G, DEFAULT_MAX_PGA_G).unwrap_err();
        assert_eq!(e.line, 2, "{e}");
    }

    #[test]
    fn bad_header_values_are_named() {
        for (h, what) in [("NPTS= nan, DT= 0.01", "NPTS = `nan`"), ("NPTS= -3, DT= 0.01", "NPTS = `-3`"), ("NPTS= 2.5, DT= 0.01", "NPTS = `2.5`"),
                          ("NPTS= 2, DT= nan", "DT = `nan`"), ("NPTS= 2, DT= -0.01", "DT = `-0.01`"), ("NPTS= 2, DT= 1e300", "DT = 1e300"),
                          ("NPTS= 2, DT= 1e-300", "DT = 1e-300"), ("NPTS= 2", "no DT"), ("nan 0.01 NPTS, DT", "NPTS = `nan`")] {
            let e = parse_at2(&at2("G", h, " 0.1 0.2"), "h.AT2", NO_BOUND).unwrap_err();
            assert_eq!(e.line, 4, "{h}: {e}");
            assert!(e.message.contains(what), "{h}: {e}");
        }
        // A record longer than a day (a legitimate step, a crafted count) is refused before reading.
        let e = parse_at2(&at2("G", "NPTS= 9000000, DT= 0.5", &" 0.1".repeat(100)), "long.AT2", NO_BOUND).unwrap_err();
        assert!(e.message.contains("more values") || e.message.contains("at most"), "{e}");
    }

    #[test]
    fn carriage_return_only_line_endings() {
        let text = at2("G", "NPTS= 3, DT= 0.01 SEC", " 0.1 0.2\n 0.3").replace('\n', "\r");
        assert_eq!(parse_at2(&text, "mac.AT2", NO_BOUND).unwrap().accel.len(), 3);
        let m = parse_table("0,0.1\r0.01,0.2\r0.02,0.3\r", "mac.csv", None, G, NO_BOUND).unwrap();
        assert_eq!(m.accel.len(), 3);
        let e = parse_table("0,0.1\r0.01,x\r", "mac.csv", None, G, NO_BOUND).unwrap_err();
        assert_eq!(e.line, 2);
    }

    #[test]
    fn both_header_layouts() {
        assert_eq!(parse_at2_header("NPTS=   4172, DT=   .0100 SEC,    "), Some(Ok((4172, 0.01))));
        assert_eq!(parse_at2_header("NPTS=   2000, DT= 0.0200 SEC"), Some(Ok((2000, 0.02))));
        assert_eq!(parse_at2_header("4096    0.0100    NPTS, DT"), Some(Ok((4096, 0.01))));
        assert_eq!(parse_at2_header("ACCELERATION TIME SERIES IN UNITS OF G"), None);
    }

    #[test]
    fn fortran_reals() {
        assert_eq!(parse_real("-.1541004E-03"), Some(-0.1541004e-3));
        assert_eq!(parse_real("1.0D+00"), Some(1.0));
        assert_eq!(parse_real("abc"), None);
    }

    #[test]
    fn a_bad_first_data_row_is_an_error_not_a_header() {
        for (text, bad) in [("0,nan\n0.01,0.2\n", "nan"), ("0.00,0.3O\n0.01,0.2\n", "0.3O")] {
            let e = parse_table(text, "bad.csv", None, 9.81, NO_BOUND).unwrap_err();
            assert_eq!(e.line, 1, "{e}");
            assert!(e.to_string().contains(bad), "{e}");
        }
        // A real header is still skipped; a huge bad token is not echoed whole.
        assert_eq!(parse_table("time,accel\n0,0.1\n0.01,0.2\n", "ok.csv", None, 1.0, NO_BOUND).unwrap().accel.len(), 2);
        let long = format!("0,{}\n", "x".repeat(100_000));
        assert!(parse_table(&long, "long.csv", None, 1.0, NO_BOUND).unwrap_err().to_string().len() < 300);
    }

    #[test]
    fn crafted_npts_is_refused_not_allocated() {
        // NPTS far beyond what the text holds used to reserve terabytes (abort) or overflow (panic).
        for npts in ["1000000000000", "1e20", "18446744073709551615"] {
            let text = format!("A\nB\nACCELERATION IN UNITS OF G\nNPTS= {npts}, DT= 0.01 SEC\n 0.1 0.2\n");
            let e = parse_at2(&text, "crafted.AT2", NO_BOUND).unwrap_err();
            assert_eq!((e.line, e.source.as_str()), (4, "crafted.AT2"), "{e}");
            assert!(e.to_string().contains("more values than the file"), "{e}");
        }
    }

    #[test]
    fn at2_errors_name_line() {
        let text = "A\nB\nACCELERATION IN UNITS OF G\nNPTS= 3, DT= 0.01 SEC\n 0.1 0.2\n 0.x\n";
        let e = parse_at2(text, "f.AT2", NO_BOUND).unwrap_err();
        assert_eq!(e.line, 6);
        assert!(e.to_string().contains("f.AT2, line 6"), "{e}");
        let short = "A\nB\nC UNITS OF G\nNPTS= 5, DT= 0.01 SEC\n 0.1 0.2\n";
        assert!(parse_at2(short, "s", NO_BOUND).unwrap_err().message.contains("NPTS = 5"));
        let long = "A\nB\nC UNITS OF G\nNPTS= 1, DT= 0.01 SEC\n 0.1 0.2\n";
        assert!(parse_at2(long, "l", NO_BOUND).unwrap_err().message.contains("more values"));
        assert!(parse_at2("x\ny\n", "h", NO_BOUND).unwrap_err().message.contains("NPTS"));
        let zero_dt = "A\nB\nC UNITS OF G\nNPTS= 1, DT= 0.0 SEC\n 0.1\n";
        assert_eq!(parse_at2(zero_dt, "z", NO_BOUND).unwrap_err().line, 4);
        let vel = "A\nB\nVELOCITY TIME SERIES IN UNITS OF CM/S\nNPTS= 1, DT= 0.01 SEC\n 0.1\n";
        assert!(parse_at2(vel, "v", NO_BOUND).unwrap_err().message.contains("not an acceleration"));
    }

    #[test]
    fn table_formats() {
        let m = parse_table("time,accel\n0,0.1\n0.01,0.2\n0.02,-0.1\n", "t.csv", None, 1.0, NO_BOUND).unwrap();
        assert_eq!(m.dt, 0.01);
        assert_eq!(m.accel, vec![0.1, 0.2, -0.1]);
        let m = parse_table("# one column\n0.1\n0.2\n", "o.txt", Some(0.02), G, NO_BOUND).unwrap();
        assert_eq!(m.accel.len(), 2);
        assert!((m.accel[0] - 0.1 * G).abs() < 1e-12);
        let e = parse_table("0,0.1\n0.01,0.2\n0.03,0.1\n", "u.csv", None, 1.0, NO_BOUND).unwrap_err();
        assert_eq!(e.line, 3);
        let e = parse_table("0,0.1\n0.01,zz\n", "n.csv", None, 1.0, NO_BOUND).unwrap_err();
        assert_eq!((e.line, e.message.contains("zz")), (2, true));
        let e = parse_table("0.1\n0.2\n", "d.txt", None, 1.0, NO_BOUND).unwrap_err();
        assert!(e.message.contains("time step"));
        let e = parse_table("0,1\n0.01,2,3\n", "c.csv", None, 1.0, NO_BOUND).unwrap_err();
        assert_eq!(e.line, 2);
    }

    #[test]
    fn byte_order_mark_and_crlf() {
        let m = parse_table("\u{feff}0.1\r\n0.2\r\n", "bom.txt", Some(0.01), 1.0, NO_BOUND).unwrap();
        assert_eq!(m.accel, vec![0.1, 0.2]);
        let m = parse_at2("\u{feff}A\r\nB\r\nC UNITS OF G\r\nNPTS= 2, DT= 0.01 SEC\r\n 0.1 0.2\r\n", "b.AT2", NO_BOUND).unwrap();
        assert_eq!(m.accel.len(), 2);
    }
}
