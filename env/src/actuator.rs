//! The actuator's pure delay: a fixed-length ring buffer at physics-step resolution.

/// Delay line holding the last `len` pushed values (zeros before anything was pushed).
/// Allocates once, at construction.
#[derive(Clone, Debug)]
pub struct DelayLine {
    buf: Vec<f64>,
    head: usize,
}

impl DelayLine {
    /// A line that can return values pushed up to `max_lag` pushes ago.
    pub fn new(max_lag: usize) -> DelayLine {
        DelayLine { buf: vec![0.0; max_lag + 1], head: 0 }
    }

    /// Append the newest value, dropping the oldest.
    #[inline]
    pub fn push(&mut self, v: f64) {
        self.head += 1;
        if self.head == self.buf.len() {
            self.head = 0;
        }
        self.buf[self.head] = v;
    }

    /// The value pushed `lag` pushes ago (0 = the newest). `lag` must be <= `max_lag`.
    #[inline]
    pub fn get(&self, lag: usize) -> f64 {
        debug_assert!(lag < self.buf.len());
        let i = if lag <= self.head { self.head - lag } else { self.head + self.buf.len() - lag };
        self.buf[i]
    }
}

#[cfg(test)]
mod tests {
    use super::DelayLine;

    #[test]
    fn delays_exactly() {
        let mut d = DelayLine::new(3);
        assert_eq!(d.get(3), 0.0);
        for i in 1..=10 {
            d.push(i as f64);
            assert_eq!(d.get(0), i as f64);
            assert_eq!(d.get(3), if i > 3 { (i - 3) as f64 } else { 0.0 });
        }
        let mut z = DelayLine::new(0);
        z.push(5.0);
        assert_eq!(z.get(0), 5.0);
    }
}
