//! Test peer: the other process of the contract tests and of the IPC benchmark.
//!
//! `send`: publishes the fixture of every wire type every 10 ms until SIGTERM.
//! `expect`: receives one sample of every type, compares it field by field and byte by byte with
//! the fixture, prints `match <type>` per type and exits 0, or 1 on a mismatch, 3 on time-out.
//! `pong-iox` / `pong-uds`: the benchmark's echo side.

use clap::{Parser, Subcommand};
use core::time::Duration;
use igrasp_config::Config;
use igrasp_tests::fixtures::{self, bytes_of};
use node::ipc::{Ipc, IpcError};
use shm_types::Message;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
struct Args {
    #[command(subcommand)]
    mode: Mode,
}

#[derive(Subcommand)]
enum Mode {
    Send,
    Expect,
    /// Answers every `igrasp/bench/ping` sample of `--bytes` bytes with a 64 B pong.
    PongIox {
        #[arg(long)]
        bytes: usize,
    },
    /// Connects to the Unix socket `--path` and answers every `--bytes`-byte message with 64 B;
    /// with `--spin`, polls a non-blocking socket instead of sleeping in read(2).
    PongUds {
        #[arg(long)]
        path: std::path::PathBuf,
        #[arg(long)]
        bytes: usize,
        #[arg(long)]
        spin: bool,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    let result = match args.mode {
        Mode::Send => send(),
        Mode::Expect => expect(),
        Mode::PongIox { bytes } => igrasp_tests_pong::iox(bytes),
        Mode::PongUds { path, bytes, spin } => igrasp_tests_pong::uds(&path, bytes, spin),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("contract_peer: {e}");
            ExitCode::from(2)
        }
    }
}

fn open(name: &str) -> Result<Ipc, Box<dyn std::error::Error>> {
    let config = Config::load_for_process(None)?;
    Ok(Ipc::open(name, &config.ipc)?)
}

fn send() -> Result<ExitCode, Box<dyn std::error::Error>> {
    let ipc = open("contract_sender")?;
    let frames = ipc.frame_publisher(fixtures::camera_payload().len())?;
    let g = ipc.publisher()?;
    let q = ipc.publisher()?;
    let dq = ipc.publisher()?;
    let da = ipc.publisher()?;
    let mr = ipc.publisher()?;
    let ms = ipc.publisher()?;
    let arm = ipc.publisher()?;
    let tau = ipc.publisher()?;
    let grip = ipc.publisher()?;
    let stop = ipc.publisher()?;
    let ctl = ipc.publisher()?;
    let rec = ipc.publisher()?;
    let truth = ipc.publisher()?;
    let poses = ipc.publisher()?;
    let events = ipc.publisher()?;
    let payload = fixtures::camera_payload();
    eprintln!("contract_sender: ready process=contract_sender");
    while ipc.wait(Duration::from_millis(10)) {
        frames.send_with(fixtures::camera_header(), |p| p.copy_from_slice(&payload))?;
        g.send_with(|s| *s = fixtures::grounding())?;
        q.send(fixtures::query())?;
        dq.send(fixtures::question())?;
        da.send(fixtures::answer())?;
        mr.send(fixtures::motion_request())?;
        ms.send(fixtures::motion_status())?;
        arm.send(fixtures::arm_state())?;
        tau.send(fixtures::torque_command())?;
        grip.send(fixtures::gripper_command())?;
        stop.send(fixtures::stop_request())?;
        ctl.send(fixtures::controller_state())?;
        rec.send(fixtures::arm_recovery())?;
        truth.send(fixtures::scene_truth())?;
        poses.send(fixtures::object_poses())?;
        events.send(fixtures::dialogue_event())?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Compares the next sample of `M`, if one arrived, with `fixture`.
fn check<M: Message + PartialEq>(
    sub: &mut node::ipc::Subscriber<M>,
    fixture: &M,
    seen: &mut bool,
    mismatches: &mut u32,
) -> Result<(), IpcError> {
    if *seen {
        // Keep draining: a lossless service makes its sender wait on a full buffer.
        while sub.receive()?.is_some() {}
        return Ok(());
    }
    if let Some(sample) = sub.receive()? {
        *seen = true;
        let name = M::TOPIC.service_name();
        if sample == *fixture && bytes_of(&sample) == bytes_of(fixture) && sample.validate().is_ok()
        {
            println!("match {name}");
        } else {
            *mismatches += 1;
            println!("MISMATCH {name}:\n got  {:?}\n want {:?}", sample, fixture);
        }
    }
    Ok(())
}

fn expect() -> Result<ExitCode, Box<dyn std::error::Error>> {
    let ipc = open("contract_receiver")?;
    let mut frames = ipc.frame_subscriber(fixtures::camera_header().payload_len())?;
    let mut g = ipc.subscriber()?;
    let mut q = ipc.subscriber()?;
    let mut dq = ipc.subscriber()?;
    let mut da = ipc.subscriber()?;
    let mut mr = ipc.subscriber()?;
    let mut ms = ipc.subscriber()?;
    let mut arm = ipc.subscriber()?;
    let mut tau = ipc.subscriber()?;
    let mut grip = ipc.subscriber()?;
    let mut stop = ipc.subscriber()?;
    let mut ctl = ipc.subscriber()?;
    let mut rec = ipc.subscriber()?;
    let mut truth = ipc.subscriber()?;
    let mut poses = ipc.subscriber()?;
    let mut events = ipc.subscriber()?;
    eprintln!("contract_receiver: ready process=contract_receiver");
    let mut seen = [false; 16];
    let mut mismatches = 0;
    let deadline = Instant::now() + Duration::from_secs(30);
    let (header, payload) = (fixtures::camera_header(), fixtures::camera_payload());
    while seen.iter().any(|s| !s) && Instant::now() < deadline && ipc.wait(Duration::from_millis(1))
    {
        if !seen[0]
            && let Some(frame) = frames.receive()?
        {
            seen[0] = true;
            if *frame.header() == header
                && bytes_of(frame.header()) == bytes_of(&header)
                && frame.payload() == payload.as_slice()
            {
                println!("match {}", shm_types::Topic::CameraFrames.service_name());
            } else {
                mismatches += 1;
                println!("MISMATCH camera frame: {:?}", frame.header());
            }
        }
        check(
            &mut g,
            &fixtures::grounding(),
            &mut seen[1],
            &mut mismatches,
        )?;
        check(&mut q, &fixtures::query(), &mut seen[2], &mut mismatches)?;
        check(
            &mut dq,
            &fixtures::question(),
            &mut seen[3],
            &mut mismatches,
        )?;
        check(&mut da, &fixtures::answer(), &mut seen[4], &mut mismatches)?;
        check(
            &mut mr,
            &fixtures::motion_request(),
            &mut seen[5],
            &mut mismatches,
        )?;
        check(
            &mut ms,
            &fixtures::motion_status(),
            &mut seen[6],
            &mut mismatches,
        )?;
        check(
            &mut arm,
            &fixtures::arm_state(),
            &mut seen[7],
            &mut mismatches,
        )?;
        check(
            &mut tau,
            &fixtures::torque_command(),
            &mut seen[8],
            &mut mismatches,
        )?;
        check(
            &mut grip,
            &fixtures::gripper_command(),
            &mut seen[9],
            &mut mismatches,
        )?;
        check(
            &mut stop,
            &fixtures::stop_request(),
            &mut seen[10],
            &mut mismatches,
        )?;
        check(
            &mut ctl,
            &fixtures::controller_state(),
            &mut seen[11],
            &mut mismatches,
        )?;
        check(
            &mut rec,
            &fixtures::arm_recovery(),
            &mut seen[12],
            &mut mismatches,
        )?;
        check(
            &mut truth,
            &fixtures::scene_truth(),
            &mut seen[13],
            &mut mismatches,
        )?;
        check(
            &mut poses,
            &fixtures::object_poses(),
            &mut seen[14],
            &mut mismatches,
        )?;
        check(
            &mut events,
            &fixtures::dialogue_event(),
            &mut seen[15],
            &mut mismatches,
        )?;
    }
    if mismatches > 0 {
        return Ok(ExitCode::FAILURE);
    }
    if seen.iter().any(|s| !s) {
        println!("TIMEOUT: received {seen:?}");
        return Ok(ExitCode::from(3));
    }
    Ok(ExitCode::SUCCESS)
}

/// The benchmark's echo side.
mod igrasp_tests_pong {
    use super::*;
    use igrasp_tests::pingpong;

    pub fn iox(bytes: usize) -> Result<ExitCode, Box<dyn std::error::Error>> {
        let mut pong = pingpong::IoxEnd::open("bench_pong", bytes, pingpong::Side::Pong)?;
        eprintln!("bench_pong: ready process=bench_pong");
        pong.serve()?;
        Ok(ExitCode::SUCCESS)
    }

    pub fn uds(
        path: &std::path::Path,
        bytes: usize,
        spin: bool,
    ) -> Result<ExitCode, Box<dyn std::error::Error>> {
        let mut stream = std::os::unix::net::UnixStream::connect(path)?;
        stream.set_nonblocking(spin)?;
        let mut buf = vec![0u8; bytes];
        let pong = [0u8; pingpong::PONG_BYTES];
        loop {
            if pingpong::read_exact_polling(&mut stream, &mut buf).is_err() {
                return Ok(ExitCode::SUCCESS);
            }
            pingpong::write_all_polling(&mut stream, &pong)?;
        }
    }
}
