//! Logging that never blocks the thread that logs: each formatted line goes into a bounded queue
//! that a logger thread of its own writes out. When the queue is full (the sink is slow or
//! stuck: a terminal scrolled back, a pipe nobody reads) the line is dropped and counted, and the
//! logger says how many were dropped once it writes again. The controller's io thread, which
//! hands stops to the 1 kHz thread, must never wait on stderr.

use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Lines the queue holds before it drops.
pub const LOG_QUEUE_LINES: usize = 1024;

/// What goes to the logger thread.
enum Item {
    Line(Vec<u8>),
    /// Write everything before this, then answer.
    Flush(Sender<()>),
}

/// The sending side of the log queue; a [`tracing_subscriber::fmt::MakeWriter`].
#[derive(Clone)]
pub struct LogQueue {
    tx: Sender<Item>,
    dropped: Arc<AtomicU64>,
}

impl LogQueue {
    /// A queue of `lines` lines whose logger thread writes to `sink`.
    pub fn spawn<W: Write + Send + 'static>(sink: W, lines: usize) -> Self {
        let (tx, rx) = bounded(lines);
        let dropped = Arc::new(AtomicU64::new(0));
        let counted = Arc::clone(&dropped);
        let _ = std::thread::Builder::new()
            .name("logger".into())
            .spawn(move || write_out(rx, sink, &counted));
        Self { tx, dropped }
    }

    /// Lines dropped so far because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Waits at most `timeout` in all for the logger to write every line queued before the
    /// call; false when it did not (a stuck sink).
    pub fn flush(&self, timeout: Duration) -> bool {
        let deadline = std::time::Instant::now() + timeout;
        let (done_tx, done_rx) = bounded(1);
        if self
            .tx
            .send_deadline(Item::Flush(done_tx), deadline)
            .is_err()
        {
            return false;
        }
        done_rx.recv_deadline(deadline).is_ok()
    }

    fn push(&self, line: Vec<u8>) {
        match self.tx.try_send(Item::Line(line)) {
            Ok(()) => {}
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// The logger thread: writes lines as they come, and the count of lines dropped since it last
/// wrote when there are any.
fn write_out<W: Write>(rx: Receiver<Item>, mut sink: W, dropped: &AtomicU64) {
    let mut reported = 0;
    for item in rx {
        let now_dropped = dropped.load(Ordering::Relaxed);
        if now_dropped > reported {
            let _ = writeln!(
                sink,
                "[{} log lines dropped: the log queue was full]",
                now_dropped - reported
            );
            reported = now_dropped;
        }
        match item {
            Item::Line(line) => {
                let _ = sink.write_all(&line);
            }
            Item::Flush(done) => {
                let _ = sink.flush();
                let _ = done.send(());
            }
        }
    }
}

/// One event's formatted line, queued whole when the formatter is done with it.
pub struct QueuedLine {
    queue: LogQueue,
    line: Vec<u8>,
}

impl Write for QueuedLine {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.line.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Drop for QueuedLine {
    fn drop(&mut self) {
        if !self.line.is_empty() {
            self.queue.push(core::mem::take(&mut self.line));
        }
    }
}

impl<'a> tracing_subscriber::fmt::MakeWriter<'a> for LogQueue {
    type Writer = QueuedLine;

    fn make_writer(&'a self) -> Self::Writer {
        QueuedLine {
            queue: self.clone(),
            line: Vec::with_capacity(160),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// A sink that takes nothing until it is released, then keeps what it is given.
    struct StuckSink {
        release: Receiver<()>,
        released: bool,
        got: Arc<Mutex<Vec<u8>>>,
    }

    impl Write for StuckSink {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if !self.released {
                let _ = self.release.recv();
                self.released = true;
            }
            self.got.lock().unwrap().extend_from_slice(buf);
            Ok(buf.len())
        }

        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_stuck_sink_never_blocks_the_logging_thread_and_the_dropped_lines_are_told() {
        let (release_tx, release) = bounded(1);
        let got = Arc::new(Mutex::new(Vec::new()));
        let sink = StuckSink {
            release,
            released: false,
            got: Arc::clone(&got),
        };
        let queue = LogQueue::spawn(sink, 4);
        // Each line is queued or dropped at once, whatever the sink does.
        for k in 0..50 {
            let mut w = tracing_subscriber::fmt::MakeWriter::make_writer(&queue);
            writeln!(w, "line {k}").unwrap();
        }
        // The logger holds one line in its stuck write; four wait in the queue.
        assert!(queue.dropped() >= 50 - 5, "{}", queue.dropped());
        release_tx.send(()).unwrap();
        // Once what was queued is written, the queue takes lines again.
        assert!(queue.flush(Duration::from_secs(5)));
        let mut w = tracing_subscriber::fmt::MakeWriter::make_writer(&queue);
        writeln!(w, "after").unwrap();
        drop(w);
        assert!(queue.flush(Duration::from_secs(5)));
        let text = String::from_utf8(got.lock().unwrap().clone()).unwrap();
        assert!(text.contains("line 0\n"), "{text}");
        let told = format!(
            "[{} log lines dropped: the log queue was full]",
            queue.dropped()
        );
        assert!(text.contains(&told), "{text}");
        assert!(text.ends_with("after\n"), "{text}");
    }
}
