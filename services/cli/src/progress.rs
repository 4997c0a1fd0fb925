//! Progress of long work on stderr: redrawn in place on a terminal; on a pipe or a log file,
//! whole lines at each tenth of the work and at each change of state, so that a log does
//! not fill with carriage returns.

use std::collections::VecDeque;
use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::Instant;

pub struct Progress {
    terminal: bool,
    start: Instant,
    inner: Mutex<Inner>,
}

#[derive(Default)]
struct Inner {
    /// Time and count of the reports of the current label and total over the last fifth of
    /// the work: the time left is estimated from their rate, so work resumed from an earlier
    /// run (or a round of the closed loop, or a mission's planning) does not skew it, and
    /// work that slows down as it goes (the random study's harder classes come last) is not
    /// promised at its early pace.
    counts: VecDeque<(Instant, usize)>,
    /// The last report taken.
    last: Option<Report>,
    /// A terminal line not yet ended.
    open: bool,
}

struct Report {
    label: String,
    total: usize,
    done: usize,
}

impl Progress {
    pub fn new() -> Progress {
        Progress::to(std::io::stderr().is_terminal())
    }

    fn to(terminal: bool) -> Progress {
        Progress {
            terminal,
            start: Instant::now(),
            inner: Mutex::new(Inner::default()),
        }
    }

    /// `label [####....] done/total  E s elapsed, ~L s left`. Safe to call from many
    /// threads: a count older than one already taken is dropped.
    pub fn show(&self, label: &str, done: usize, total: usize) {
        let mut inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(text) = self.render(&mut inner, label, done, total, Instant::now()) {
            // written under the lock, so that lines come out in the order they were made
            let mut err = std::io::stderr().lock();
            let _ = err.write_all(text.as_bytes());
            let _ = err.flush();
        }
    }

    /// What [`Progress::show`] writes, if anything, for a report made at `at`.
    fn render(
        &self,
        inner: &mut Inner,
        label: &str,
        done: usize,
        total: usize,
        at: Instant,
    ) -> Option<String> {
        let tenth = |done: usize| (done * 10).checked_div(total).unwrap_or(10);
        let same_work = |r: &Report| r.label == label && r.total == total;
        // Threads report their counts in any order: an older one is dropped. After a finished
        // count a lower one is a new round (the closed loop counts each anew).
        let last = inner.last.as_ref();
        if last.is_some_and(|r| same_work(r) && done < r.done && r.done < total) {
            return None;
        }
        let continues = last.is_some_and(|r| same_work(r) && done >= r.done);
        let repeat = last.is_some_and(|r| {
            continues
                && if self.terminal {
                    !inner.open && r.done == done
                } else {
                    tenth(r.done) == tenth(done)
                }
        });
        if !continues {
            inner.counts.clear();
        }
        inner.counts.push_back((at, done));
        let window = (total / 5).max(1);
        while inner.counts.len() > 1 && inner.counts[1].1 + window <= done {
            inner.counts.pop_front();
        }
        if repeat {
            return None;
        }
        inner.last = Some(Report {
            label: label.to_string(),
            total,
            done,
        });
        let (t0, base) = inner.counts[0];
        let width = 30;
        let filled = (done * width)
            .checked_div(total)
            .unwrap_or(width)
            .min(width);
        // Nothing to measure a rate on until a second count (the first report may come
        // after the first item is done).
        let left = if done > base && total >= done {
            let eta = (at - t0).as_secs_f64() / (done - base) as f64 * (total - done) as f64;
            format!("~{eta:.0} s left")
        } else {
            "time left not known yet".to_string()
        };
        let elapsed = self.start.elapsed().as_secs_f64();
        // Nothing counted yet (a mission still planning): no bar to fill.
        let line = if total == 0 {
            format!("{label}  {elapsed:.0} s elapsed")
        } else {
            format!(
                "{label} [{}{}] {done}/{total}  {elapsed:.0} s elapsed, {left}",
                "#".repeat(filled),
                ".".repeat(width - filled),
            )
        };
        if !self.terminal {
            return Some(format!("{line}\n"));
        }
        inner.open = !(total > 0 && done >= total);
        // \x1b[K clears what a longer line before left on the right
        Some(format!(
            "\r\x1b[K{line}{}",
            if inner.open { "" } else { "\n" }
        ))
    }

    /// Ends a line left open on a terminal (before other output, or when work stops early).
    pub fn finish(&self) {
        let mut inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        if std::mem::take(&mut inner.open) {
            eprintln!();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    impl Progress {
        fn render_now(&self, label: &str, done: usize, total: usize) -> Option<String> {
            let mut inner = self.inner.lock().unwrap();
            self.render(&mut inner, label, done, total, Instant::now())
        }

        /// What counting 1..=total writes.
        fn count_all(&self, label: &str, total: usize) -> Vec<String> {
            (1..=total)
                .filter_map(|d| self.render_now(label, d, total))
                .collect()
        }
    }

    #[test]
    fn a_log_gets_a_line_per_tenth_and_per_state() {
        let p = Progress::to(false);
        let lines = p.count_all("GPM legs", 41);
        assert_eq!(lines.len(), 11, "{lines:?}");
        assert!(lines.iter().all(|l| l.ends_with('\n') && !l.contains('\r')));
        assert!(lines[10].starts_with("GPM legs [##############################] 41/41"));
        let p = Progress::to(false);
        assert!(p.render_now("planning", 0, 0).is_some());
        assert!(p.render_now("planning", 0, 0).is_none());
        assert!(p.render_now("running", 0, 40).is_some());
        assert!(p.render_now("running", 3, 40).is_none());
        assert!(p.render_now("running", 4, 40).is_some());
    }

    #[test]
    fn a_terminal_gets_every_count_redrawn_and_the_last_ends_its_line() {
        let p = Progress::to(true);
        let lines = p.count_all("samples", 4);
        assert_eq!(lines.len(), 4);
        assert!(lines.iter().all(|l| l.starts_with('\r')));
        assert!(lines[3].ends_with('\n') && !lines[2].ends_with('\n'));
        assert!(lines[0].contains("time left not known yet"));
        assert!(lines[1].contains("s left"));
        // a state with nothing to count stays on its line; a finished count is not redrawn
        let planning = p.render_now("planning", 0, 0).unwrap();
        assert!(
            !planning.ends_with('\n') && !planning.contains("0/0"),
            "{planning:?}"
        );
        assert!(p.render_now("done", 4, 4).unwrap().ends_with('\n'));
        assert!(p.render_now("done", 4, 4).is_none());
    }

    #[test]
    fn the_time_left_follows_the_recent_pace() {
        // 10 items at 1 s each, then 10 at 3 s each, of 30; a fifth of the work is 6 items
        let p = Progress::to(true);
        let t0 = Instant::now();
        let mut at = t0;
        let mut last = None;
        for d in 1..=20 {
            at += Duration::from_secs(if d <= 10 { 1 } else { 3 });
            let mut inner = p.inner.lock().unwrap();
            if let Some(l) = p.render(&mut inner, "samples", d, 30, at) {
                last = Some(l);
            }
        }
        // from the rate since count 14: 3 s per item, 10 left (the whole run's rate: 20 s)
        let last = last.unwrap();
        assert!(
            last.contains(" 20/30 ") && last.contains("~30 s left"),
            "{last}"
        );
    }

    #[test]
    fn counts_out_of_order_are_dropped_and_a_new_round_starts_anew() {
        let p = Progress::to(true);
        assert!(p.render_now("GPM legs", 2, 8).is_some());
        assert!(p.render_now("GPM legs", 1, 8).is_none());
        assert!(p.render_now("GPM legs", 8, 8).unwrap().ends_with('\n'));
        // the next round of the closed loop: the same label and total, counted from 1
        let next = p.render_now("GPM legs", 1, 8).unwrap();
        assert!(next.contains(" 1/8 ") && next.contains("time left not known yet"));
    }
}
