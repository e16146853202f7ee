//! Wall and on-CPU time of a section, so timings stay meaningful on a shared machine where
//! wall time also counts the other processes' turns. Used by training (stage times), the
//! evaluation (prediction times) and `rom-train bench`.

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

    /// The time since [`Stopwatch::start`].
    pub fn elapsed(&self) -> Elapsed {
        let cpu_s = match (self.cpu, thread_seconds()) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        };
        Elapsed {
            wall_s: self.wall.elapsed().as_secs_f64(),
            cpu_s,
        }
    }
}

/// A measured duration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Elapsed {
    /// Wall time (s).
    pub wall_s: f64,
    /// On-CPU time of the measuring thread (s); `NaN` where the platform does not report it.
    pub cpu_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_time_advances_with_work() {
        // Busy for at least 50 ms of wall time: however loaded the machine, some of that is
        // on-CPU, and on-CPU time can never exceed wall time. The kernel accounts run time
        // at scheduler ticks and switches: one 4 ms tick of slack on the upper bound.
        let sw = Stopwatch::start();
        let mut x = 0.0f64;
        let mut i = 0u64;
        while sw.elapsed().wall_s < 0.05 {
            x += (i as f64).sqrt();
            i += 1;
        }
        let Elapsed {
            wall_s: wall,
            cpu_s: cpu,
        } = sw.elapsed();
        assert!(x > 0.0 && wall >= 0.05);
        if cpu.is_finite() {
            assert!(cpu > 0.0 && cpu <= wall + 0.004, "cpu {cpu} wall {wall}");
        }
    }
}
