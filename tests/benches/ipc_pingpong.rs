//! Process-to-process ping-pong latency, iceoryx2 against a Unix domain socket, in one run.
//!
//! `cargo bench -p igrasp_tests --bench ipc_pingpong` prints round-trip percentiles for a 64 B
//! message and a 640x480 RGB-D frame (1 536 000 B) answered by a 64 B pong, and the ratios. The
//! socket runs twice: blocking in read(2) as usual, and busy-polling a non-blocking socket, which
//! is how iceoryx2 is measured here (so the comparison is not just scheduler wake-ups).
//! Set `IGRASP_BENCH_SCALE` (default 1.0) to run more or fewer round trips.

use hdrhistogram::Histogram;
use igrasp_tests::harness::{Spawned, unique_prefix};
use igrasp_tests::pingpong::{IoxEnd, PONG_BYTES, Side, read_exact_polling, write_all_polling};
use std::os::unix::net::UnixListener;
use std::path::Path;
use std::time::{Duration, Instant};

const PEER: &str = env!("CARGO_BIN_EXE_contract_peer");

struct Stats {
    p50: u64,
    p99: u64,
    p999: u64,
    max: u64,
    n: u64,
}

fn stats(h: &Histogram<u64>) -> Stats {
    Stats {
        p50: h.value_at_quantile(0.5),
        p99: h.value_at_quantile(0.99),
        p999: h.value_at_quantile(0.999),
        max: h.max(),
        n: h.len(),
    }
}

fn iceoryx2(bytes: usize, warmup: usize, iters: usize) -> Stats {
    let prefix = unique_prefix("bench");
    // SAFETY: single-threaded at this point; the variable is read by Config::load_for_process.
    unsafe { std::env::set_var(igrasp_config::IPC_PREFIX_ENV, &prefix) };
    let mut pong = Spawned::start(
        Path::new(PEER),
        &["pong-iox", "--bytes", &bytes.to_string()],
        &prefix,
    );
    pong.wait_ready();
    let ping = IoxEnd::open("bench_ping", bytes, Side::Ping).expect("ping side");
    let message = vec![7u8; bytes];
    ping.connect(&message, Duration::from_secs(10))
        .expect("connect");
    let mut h = Histogram::<u64>::new(3).expect("histogram");
    for i in 0..warmup + iters {
        let ns = ping
            .round_trip(&message, (i % 250) as u8)
            .expect("round trip");
        if i >= warmup {
            h.record(ns).expect("record");
        }
    }
    pong.signal(libc::SIGTERM);
    pong.wait_exit(Duration::from_secs(10));
    stats(&h)
}

fn unix_socket(bytes: usize, warmup: usize, iters: usize, spin: bool) -> Stats {
    let path = std::env::temp_dir().join(format!("igrasp_bench_{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path).expect("bind");
    let path_arg = path.to_string_lossy().into_owned();
    let bytes_arg = bytes.to_string();
    let mut args = vec!["pong-uds", "--path", &path_arg, "--bytes", &bytes_arg];
    if spin {
        args.push("--spin");
    }
    let _pong = Spawned::start(Path::new(PEER), &args, "unused");
    let (mut stream, _) = listener.accept().expect("accept");
    stream.set_nonblocking(spin).expect("socket mode");
    let message = vec![7u8; bytes];
    let mut reply = [0u8; PONG_BYTES];
    let mut h = Histogram::<u64>::new(3).expect("histogram");
    for i in 0..warmup + iters {
        let start = Instant::now();
        write_all_polling(&mut stream, &message).expect("write");
        read_exact_polling(&mut stream, &mut reply).expect("read");
        if i >= warmup {
            h.record(start.elapsed().as_nanos() as u64).expect("record");
        }
    }
    drop(stream);
    let _ = std::fs::remove_file(&path);
    stats(&h)
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

fn main() {
    let scale: f64 = std::env::var("IGRASP_BENCH_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.0);
    let n = |base: usize| ((base as f64 * scale) as usize).max(10);
    let frame = shm_types::frame_payload_len(640, 480);
    println!("process-to-process round trip (ping + 64 B pong), microseconds");
    println!(
        "{:<22} {:<10} {:>9} {:>9} {:>9} {:>9} {:>8}",
        "message", "transport", "p50", "p99", "p99.9", "max", "n"
    );
    for (label, bytes, iters) in [
        ("64 B", 64, n(100_000)),
        ("640x480 RGB-D frame", frame, n(2_000)),
    ] {
        let warmup = (iters / 10).max(10);
        let iox = iceoryx2(bytes, warmup, iters);
        let uds = unix_socket(bytes, warmup, iters, false);
        let spin = unix_socket(bytes, warmup, iters, true);
        for (name, s) in [("iceoryx2", &iox), ("uds block", &uds), ("uds spin", &spin)] {
            println!(
                "{label:<22} {name:<10} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>8}",
                us(s.p50),
                us(s.p99),
                us(s.p999),
                us(s.max),
                s.n
            );
        }
        for (name, s) in [("block/iox", &uds), ("spin/iox", &spin)] {
            let (p50, p99) = (s.p50 as f64 / iox.p50 as f64, s.p99 as f64 / iox.p99 as f64);
            println!("{label:<22} {name:<10} {p50:>8.1}x {p99:>8.1}x");
        }
    }
}
