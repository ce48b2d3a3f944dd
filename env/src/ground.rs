//! Ground motions: a uniformly sampled acceleration record, its readers (PEER AT2, CSV/text) and
//! scaling. Accelerations are stored in m/s^2; files are read in g unless told otherwise.

use std::fmt;
use std::path::Path;

use crate::units::G;

/// A uniformly sampled table (ground) acceleration record. Sample `i` is at time `i * dt`.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundMotion {
    /// Human-readable name (file name, suite id, or generator preset).
    pub name: String,
    /// Sampling interval, s.
    pub dt: f64,
    /// Acceleration samples, m/s^2.
    pub accel: Vec<f64>,
}

/// An error reading or building a record: which source, which line (1-based, 0 = not line-specific).
#[derive(Clone, Debug, PartialEq)]
pub struct MotionError {
    pub source: String,
    pub line: usize,
    pub message: String,
}

impl fmt::Display for MotionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "{}, line {}: {}", self.source, self.line, self.message)
        } else {
            write!(f, "{}: {}", self.source, self.message)
        }
    }
}

impl std::error::Error for MotionError {}

fn err(source: &str, line: usize, message: impl Into<String>) -> MotionError {
    MotionError { source: source.to_string(), line, message: message.into() }
}

impl GroundMotion {
    /// Build from samples in m/s^2, checking `dt` and every value.
    pub fn new(name: impl Into<String>, dt: f64, accel: Vec<f64>) -> Result<GroundMotion, MotionError> {
        let name = name.into();
        if !(dt.is_finite() && dt > 0.0) {
            return Err(err(&name, 0, format!("time step dt = {dt} must be a finite number > 0")));
        }
        if accel.is_empty() {
            return Err(err(&name, 0, "record has no samples"));
        }
        if let Some(i) = accel.iter().position(|a| !a.is_finite()) {
            return Err(err(&name, 0, format!("sample {i} is not a finite number ({})", accel[i])));
        }
        Ok(GroundMotion { name, dt, accel })
    }

    /// Build from samples in g.
    pub fn from_g(name: impl Into<String>, dt: f64, accel_g: &[f64]) -> Result<GroundMotion, MotionError> {
        GroundMotion::new(name, dt, accel_g.iter().map(|a| a * G).collect())
    }

    /// Duration of the record, `npts * dt`, s.
    pub fn duration(&self) -> f64 {
        self.accel.len() as f64 * self.dt
    }

    /// Peak absolute acceleration, m/s^2.
    pub fn pga(&self) -> f64 {
        self.accel.iter().fold(0.0_f64, |m, a| m.max(a.abs()))
    }

    /// Multiply every sample by `factor`.
    pub fn scaled(&self, factor: f64) -> Result<GroundMotion, MotionError> {
        if !factor.is_finite() {
            return Err(err(&self.name, 0, format!("scale factor {factor} must be finite")));
        }
        Ok(GroundMotion { name: self.name.clone(), dt: self.dt, accel: self.accel.iter().map(|a| a * factor).collect() })
    }

    /// Scale so the peak absolute acceleration is `pga_g` (in g).
    pub fn scaled_to_pga(&self, pga_g: f64) -> Result<GroundMotion, MotionError> {
        if !(pga_g.is_finite() && pga_g >= 0.0) {
            return Err(err(&self.name, 0, format!("target PGA {pga_g} g must be a finite number >= 0")));
        }
        let pga = self.pga();
        if pga == 0.0 {
            return Err(err(&self.name, 0, "record is all zeros: cannot scale to a PGA"));
        }
        self.scaled(pga_g * G / pga)
    }

    /// Acceleration at time `t` by linear interpolation; zero before 0 and one step after the last
    /// sample (the record ramps to rest over one `dt`), m/s^2.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        self.at_sample(t / self.dt)
    }

    /// Acceleration at fractional sample position `s = t / dt` (see [`GroundMotion::at`]).
    #[inline]
    pub fn at_sample(&self, s: f64) -> f64 {
        let n = self.accel.len();
        // Also false for NaN. Before 0 and from one step after the last sample on, the table is at rest.
        if !(s >= 0.0 && s < n as f64) {
            return 0.0;
        }
        // SAFETY: 0 <= s < n <= usize::MAX, so the truncation is in range (and equals floor).
        let i: usize = unsafe { s.to_int_unchecked() };
        let frac = s - i as f64;
        let a0 = self.accel[i];
        let a1 = if i + 1 < n { self.accel[i + 1] } else { 0.0 };
        a0 + frac * (a1 - a0)
    }
}

/// Parse a Fortran-style real (`.123E-03`, `1.0D+00`).
fn parse_real(tok: &str) -> Option<f64> {
    let t = tok.trim_end_matches(',');
    let v = t.parse::<f64>().ok().or_else(|| t.replace(['D', 'd'], "E").parse::<f64>().ok())?;
    v.is_finite().then_some(v)
}

/// Read the NPTS / DT header line of an AT2 file, in either PEER layout:
/// `NPTS=   4172, DT=   .0100 SEC` (NGA-West2) or `4096    0.0100    NPTS, DT` (older).
fn parse_at2_header(line: &str) -> Option<(usize, f64)> {
    let upper = line.to_ascii_uppercase();
    if upper.contains("NPTS=") || upper.contains("NPTS =") {
        let after = |key: &str| -> Option<&str> {
            let k = upper.find(key)?;
            let rest = &line[k + key.len()..];
            let rest = rest.trim_start_matches([' ', '=']);
            rest.split(|c: char| c == ',' || c.is_whitespace()).find(|s| !s.is_empty())
        };
        let npts = after("NPTS")?.parse::<f64>().ok()?;
        let dt = parse_real(after("DT")?)?;
        if npts < 0.0 || npts.fract() != 0.0 {
            return None;
        }
        return Some((npts as usize, dt));
    }
    if upper.contains("NPTS") && upper.contains("DT") {
        let nums: Vec<&str> = line.split(|c: char| c == ',' || c.is_whitespace()).filter(|s| !s.is_empty()).collect();
        if nums.len() >= 2 {
            let npts = nums[0].parse::<f64>().ok()?;
            let dt = parse_real(nums[1])?;
            if npts < 0.0 || npts.fract() != 0.0 {
                return None;
            }
            return Some((npts as usize, dt));
        }
    }
    None
}

/// Parse the text of a PEER AT2 file (accelerations in g). `source` names it in errors.
pub fn parse_at2(text: &str, source: &str) -> Result<GroundMotion, MotionError> {
    let lines: Vec<&str> = text.trim_start_matches('\u{feff}').lines().collect();
    // The header is four lines; the fourth carries NPTS and DT. Accept it anywhere in the first ten.
    let (hline, (npts, dt)) = lines
        .iter()
        .take(10)
        .enumerate()
        .find_map(|(i, l)| parse_at2_header(l).map(|h| (i, h)))
        .ok_or_else(|| err(source, 4.min(lines.len().max(1)), "no NPTS/DT header found in the first 10 lines (expected `NPTS= n, DT= dt SEC` or `n dt NPTS, DT`)"))?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(err(source, hline + 1, format!("DT = {dt} must be > 0")));
    }
    if npts == 0 {
        return Err(err(source, hline + 1, "NPTS = 0: the record is empty"));
    }
    if !lines.iter().take(hline).any(|l| l.to_ascii_uppercase().contains("UNITS OF G")) {
        // Every PEER acceleration file states its units; refuse velocity/displacement files.
        let what = lines.iter().take(hline).find(|l| {
            let u = l.to_ascii_uppercase();
            u.contains("VELOCITY") || u.contains("DISPLACEMENT")
        });
        if let Some(w) = what {
            return Err(err(source, 0, format!("not an acceleration record (header says: {})", w.trim())));
        }
    }
    // Every value takes at least one character and a separator: a header promising more than the
    // file can hold is refused before anything is allocated for it (a crafted NPTS must not abort).
    let room = text.len() / 2 + 1;
    if npts > room {
        return Err(err(source, hline + 1, format!("NPTS = {npts} is more values than the file's {} bytes can hold", text.len())));
    }
    let mut accel = Vec::with_capacity(npts);
    for (i, line) in lines.iter().enumerate().skip(hline + 1) {
        for tok in line.split_whitespace() {
            let v = parse_real(tok).ok_or_else(|| err(source, i + 1, format!("`{tok}` is not a number")))?;
            if accel.len() == npts {
                return Err(err(source, i + 1, format!("more values than NPTS = {npts}")));
            }
            accel.push(v);
        }
    }
    if accel.len() < npts {
        return Err(err(source, lines.len(), format!("file ends after {} values; header says NPTS = {npts}", accel.len())));
    }
    GroundMotion::from_g(source, dt, &accel)
}

/// Read a PEER AT2 file (accelerations in g).
pub fn read_at2(path: &Path) -> Result<GroundMotion, MotionError> {
    let source = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| err(&source, 0, format!("cannot read: {e}")))?;
    parse_at2(&text, &source)
}

/// A token as an error message shows it: whole if short, else its first characters.
fn shorten(tok: &str) -> String {
    const MAX: usize = 40;
    if tok.chars().count() <= MAX {
        tok.to_string()
    } else {
        format!("{}... ({} characters)", tok.chars().take(MAX).collect::<String>(), tok.chars().count())
    }
}

/// Parse CSV / whitespace text: either `time, accel` per line, or one `accel` per line with `dt` given.
/// Blank lines and `#` comments are skipped, as is one header line at the top in which no token is a
/// number (a row with a number in it is data: a bad value there is an error naming it).
/// `accel_unit_m_s2` converts the file's unit to m/s^2 (G for files in g).
pub fn parse_table(text: &str, source: &str, dt: Option<f64>, accel_unit_m_s2: f64) -> Result<GroundMotion, MotionError> {
    let mut times = Vec::new();
    let mut accel = Vec::new();
    let mut columns: Option<usize> = None;
    let mut seen_data = false;
    // A UTF-8 byte-order mark would otherwise turn a first data line into a "header".
    for (i, raw) in text.trim_start_matches('\u{feff}').lines().enumerate() {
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
    GroundMotion::new(source, dt, accel.iter().map(|a| a * accel_unit_m_s2).collect())
}

/// Read a CSV / text record from a file; see [`parse_table`].
pub fn read_table(path: &Path, dt: Option<f64>, accel_unit_m_s2: f64) -> Result<GroundMotion, MotionError> {
    let source = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| err(&source, 0, format!("cannot read: {e}")))?;
    parse_table(&text, &source, dt, accel_unit_m_s2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_header_layouts() {
        assert_eq!(parse_at2_header("NPTS=   4172, DT=   .0100 SEC,    "), Some((4172, 0.01)));
        assert_eq!(parse_at2_header("NPTS=   2000, DT= 0.0200 SEC"), Some((2000, 0.02)));
        assert_eq!(parse_at2_header("4096    0.0100    NPTS, DT"), Some((4096, 0.01)));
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
            let e = parse_table(text, "bad.csv", None, 9.81).unwrap_err();
            assert_eq!(e.line, 1, "{e}");
            assert!(e.to_string().contains(bad), "{e}");
        }
        // A real header is still skipped; a huge bad token is not echoed whole.
        assert_eq!(parse_table("time,accel\n0,0.1\n0.01,0.2\n", "ok.csv", None, 1.0).unwrap().accel.len(), 2);
        let long = format!("0,{}\n", "x".repeat(100_000));
        assert!(parse_table(&long, "long.csv", None, 1.0).unwrap_err().to_string().len() < 300);
    }

    #[test]
    fn crafted_npts_is_refused_not_allocated() {
        // NPTS far beyond what the text holds used to reserve terabytes (abort) or overflow (panic).
        for npts in ["1000000000000", "1e20", "18446744073709551615"] {
            let text = format!("A\nB\nACCELERATION IN UNITS OF G\nNPTS= {npts}, DT= 0.01 SEC\n 0.1 0.2\n");
            let e = parse_at2(&text, "crafted.AT2").unwrap_err();
            assert_eq!((e.line, e.source.as_str()), (4, "crafted.AT2"), "{e}");
            assert!(e.to_string().contains("more values than the file"), "{e}");
        }
    }

    #[test]
    fn at2_errors_name_line() {
        let text = "A\nB\nACCELERATION IN UNITS OF G\nNPTS= 3, DT= 0.01 SEC\n 0.1 0.2\n 0.x\n";
        let e = parse_at2(text, "f.AT2").unwrap_err();
        assert_eq!(e.line, 6);
        assert!(e.to_string().contains("f.AT2, line 6"), "{e}");
        let short = "A\nB\nC UNITS OF G\nNPTS= 5, DT= 0.01 SEC\n 0.1 0.2\n";
        assert!(parse_at2(short, "s").unwrap_err().message.contains("NPTS = 5"));
        let long = "A\nB\nC UNITS OF G\nNPTS= 1, DT= 0.01 SEC\n 0.1 0.2\n";
        assert!(parse_at2(long, "l").unwrap_err().message.contains("more values"));
        assert!(parse_at2("x\ny\n", "h").unwrap_err().message.contains("NPTS"));
        let zero_dt = "A\nB\nC UNITS OF G\nNPTS= 1, DT= 0.0 SEC\n 0.1\n";
        assert_eq!(parse_at2(zero_dt, "z").unwrap_err().line, 4);
        let vel = "A\nB\nVELOCITY TIME SERIES IN UNITS OF CM/S\nNPTS= 1, DT= 0.01 SEC\n 0.1\n";
        assert!(parse_at2(vel, "v").unwrap_err().message.contains("not an acceleration"));
    }

    #[test]
    fn table_formats() {
        let m = parse_table("time,accel\n0,0.1\n0.01,0.2\n0.02,-0.1\n", "t.csv", None, 1.0).unwrap();
        assert_eq!(m.dt, 0.01);
        assert_eq!(m.accel, vec![0.1, 0.2, -0.1]);
        let m = parse_table("# one column\n0.1\n0.2\n", "o.txt", Some(0.02), G).unwrap();
        assert_eq!(m.accel.len(), 2);
        assert!((m.accel[0] - 0.1 * G).abs() < 1e-12);
        let e = parse_table("0,0.1\n0.01,0.2\n0.03,0.1\n", "u.csv", None, 1.0).unwrap_err();
        assert_eq!(e.line, 3);
        let e = parse_table("0,0.1\n0.01,zz\n", "n.csv", None, 1.0).unwrap_err();
        assert_eq!((e.line, e.message.contains("zz")), (2, true));
        let e = parse_table("0.1\n0.2\n", "d.txt", None, 1.0).unwrap_err();
        assert!(e.message.contains("time step"));
        let e = parse_table("0,1\n0.01,2,3\n", "c.csv", None, 1.0).unwrap_err();
        assert_eq!(e.line, 2);
    }

    #[test]
    fn byte_order_mark_and_crlf() {
        let m = parse_table("\u{feff}0.1\r\n0.2\r\n", "bom.txt", Some(0.01), 1.0).unwrap();
        assert_eq!(m.accel, vec![0.1, 0.2]);
        let m = parse_at2("\u{feff}A\r\nB\r\nC UNITS OF G\r\nNPTS= 2, DT= 0.01 SEC\r\n 0.1 0.2\r\n", "b.AT2").unwrap();
        assert_eq!(m.accel.len(), 2);
    }

    #[test]
    fn interpolation_and_scaling() {
        let m = GroundMotion::new("m", 0.1, vec![0.0, 1.0, -1.0]).unwrap();
        assert_eq!(m.at(0.05), 0.5);
        assert!((m.at(0.15) - 0.0).abs() < 1e-12);
        assert!((m.at(0.25) - -0.5).abs() < 1e-12);
        assert_eq!(m.at(0.31), 0.0);
        assert_eq!(m.at(-1.0), 0.0);
        let s = m.scaled_to_pga(0.5).unwrap();
        assert!((s.pga() - 0.5 * G).abs() < 1e-12);
        assert!(GroundMotion::new("z", 0.1, vec![0.0]).unwrap().scaled_to_pga(0.3).is_err());
        assert!(GroundMotion::new("n", 0.1, vec![f64::NAN]).is_err());
        assert!(GroundMotion::new("d", -0.1, vec![1.0]).is_err());
    }
}
