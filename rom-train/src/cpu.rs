//! On-CPU time of the calling thread, so timings stay meaningful on a shared machine where
//! wall time also counts the other processes' turns.

/// Seconds the calling thread has run on a CPU (Linux `/proc/thread-self/schedstat`);
/// `None` where that file does not exist.
pub fn thread_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Wall and on-CPU time of a section.
#[derive(Clone, Copy, Debug)]
pub struct Stopwatch {
    wall: std::time::Instant,
    cpu: Option<f64>,
}

impl Stopwatch {
    /// Starts now.
    pub fn start() -> Self {
        Self {
            wall: std::time::Instant::now(),
            cpu: thread_seconds(),
        }
    }

    /// `(wall seconds, on-CPU seconds)` since [`Stopwatch::start`]; CPU is `NaN` where the
    /// platform does not report it.
    pub fn elapsed(&self) -> (f64, f64) {
        let cpu = match (self.cpu, thread_seconds()) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        };
        (self.wall.elapsed().as_secs_f64(), cpu)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_time_advances_with_work() {
        let sw = Stopwatch::start();
        let mut x = 0.0f64;
        for i in 0..2_000_000 {
            x += (i as f64).sqrt();
        }
        let (wall, cpu) = sw.elapsed();
        assert!(x > 0.0 && wall > 0.0);
        // On Linux the busy loop is on-CPU time, never more than wall time (+ tick slack).
        if cpu.is_finite() {
            assert!(cpu > 0.0 && cpu <= wall + 0.01, "cpu {cpu} wall {wall}");
        }
    }
}
