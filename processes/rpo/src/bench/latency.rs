//! One-way hop latency between two real processes for `PointCloud` messages: iceoryx2 with
//! event wake-up (WaitSet/listener), iceoryx2 busy-polling, and a copying baseline (the same
//! bytes over a Unix domain socket). The receiver runs here; the sender is a spawned peer
//! (`rpo bench latency-peer`). Each message is sent only after the previous one was
//! acknowledged, so no queueing inflates the numbers. Latency = receive time − send stamp, both
//! `CLOCK_MONOTONIC`.

use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use serde::Serialize;
use shared_types::clock::monotonic_ns;
use shared_types::ipc::{Inbox, Outbox, PortLimits, create_node};
use shared_types::messages::{CloudHeader, MsgHeader, Point3f};

/// How the message travels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// iceoryx2, receiver blocks on an event listener.
    IoxWait,
    /// iceoryx2, receiver busy-polls.
    IoxSpin,
    /// Unix domain socket (bytes copied through the kernel).
    Uds,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::IoxWait => "iox-wait",
            Mode::IoxSpin => "iox-spin",
            Mode::Uds => "uds",
        }
    }
}

/// Latency statistics of one (mode, size) cell, in microseconds.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    /// Transport.
    pub mode: Mode,
    /// Points per message.
    pub points: usize,
    /// Payload bytes (header + points).
    pub bytes: usize,
    /// Messages measured.
    pub count: u64,
    /// Median (µs).
    pub p50_us: f64,
    /// 90th percentile (µs).
    pub p90_us: f64,
    /// 99th percentile (µs).
    pub p99_us: f64,
    /// 99.9th percentile (µs).
    pub p999_us: f64,
    /// Maximum (µs).
    pub max_us: f64,
}

/// Settings of a benchmark run.
#[derive(Debug, Clone, Serialize)]
pub struct Settings {
    /// Cloud sizes (points).
    pub sizes: Vec<usize>,
    /// Messages measured per cell.
    pub messages: u64,
    /// Messages sent first and not measured.
    pub warmup: u64,
    /// Transports.
    pub modes: Vec<Mode>,
}

const PEER_TIMEOUT: Duration = Duration::from_secs(30);

fn cell_from(mode: Mode, points: usize, h: &Histogram<u64>) -> Cell {
    let us = |ns: u64| ns as f64 / 1000.0;
    Cell {
        mode,
        points,
        bytes: std::mem::size_of::<CloudHeader>() + points * std::mem::size_of::<Point3f>(),
        count: h.len(),
        p50_us: us(h.value_at_quantile(0.5)),
        p90_us: us(h.value_at_quantile(0.9)),
        p99_us: us(h.value_at_quantile(0.99)),
        p999_us: us(h.value_at_quantile(0.999)),
        max_us: us(h.max()),
    }
}

fn spawn_peer(mode: Mode, points: usize, total: u64, endpoint: &str) -> Result<Child> {
    let exe = std::env::current_exe().context("cannot locate the rpo binary")?;
    Command::new(exe)
        .args(["bench", "latency-peer", "--mode", mode.name(), "--points"])
        .arg(points.to_string())
        .arg("--messages")
        .arg(total.to_string())
        .arg("--endpoint")
        .arg(endpoint)
        .stdin(Stdio::null())
        .spawn()
        .context("cannot start the latency peer")
}

/// Runs every cell and returns the results (progress on stderr).
pub fn run(settings: &Settings) -> Result<Vec<Cell>> {
    let mut cells = Vec::new();
    for &mode in &settings.modes {
        for &points in &settings.sizes {
            eprint!("  {:<8} {:>6} points ... ", mode.name(), points);
            let started = Instant::now();
            let h = match mode {
                Mode::IoxWait | Mode::IoxSpin => receive_iox(mode, points, settings)?,
                Mode::Uds => receive_uds(points, settings)?,
            };
            let cell = cell_from(mode, points, &h);
            eprintln!(
                "p50 {:.2} µs ({:.1} s)",
                cell.p50_us,
                started.elapsed().as_secs_f64()
            );
            cells.push(cell);
        }
    }
    Ok(cells)
}

fn bench_prefix() -> String {
    format!("rpo_bench_{}_{}", std::process::id(), monotonic_ns())
}

fn receive_iox(mode: Mode, points: usize, s: &Settings) -> Result<Histogram<u64>> {
    let prefix = bench_prefix();
    let limits = PortLimits::default();
    let node = create_node::<ipc::Service>(&format!("{prefix}/receiver"))?;
    let rx = Inbox::<ipc::Service, [Point3f], CloudHeader>::slice(
        &node,
        &format!("{prefix}/cloud"),
        &limits,
    )?;
    let ack =
        Outbox::<ipc::Service, MsgHeader, ()>::fixed(&node, &format!("{prefix}/ack"), &limits)?;
    let total = s.warmup + s.messages;
    let mut peer = spawn_peer(mode, points, total, &prefix)?;
    let mut h = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3)?;
    let deadline = Instant::now() + PEER_TIMEOUT;
    // Invite the peer until its first message arrives (it may not be subscribed yet).
    let mut next = 1u64;
    while next <= total {
        if Instant::now() > deadline {
            let _ = peer.kill();
            bail!("latency peer ({}) stopped answering", mode.name());
        }
        if next == 1 {
            ack.send(MsgHeader::new(0, 0))?;
        }
        let got = match mode {
            Mode::IoxSpin => {
                let mut got = None;
                let spin_until =
                    Instant::now() + Duration::from_millis(if next == 1 { 10 } else { 1000 });
                while Instant::now() < spin_until {
                    if let Some(sample) = rx.try_receive()? {
                        got = Some((
                            monotonic_ns(),
                            *sample.user_header(),
                            sample.payload().len(),
                        ));
                        break;
                    }
                    std::hint::spin_loop();
                }
                got
            }
            _ => rx
                .wait_for(
                    Duration::from_millis(if next == 1 { 10 } else { 1000 }),
                    |sample| {
                        Some((
                            monotonic_ns(),
                            *sample.user_header(),
                            sample.payload().len(),
                        ))
                    },
                )
                .ok(),
        };
        let Some((t_recv, hdr, len)) = got else {
            continue;
        };
        if hdr.header.seq != next || len != points {
            bail!(
                "latency peer sent seq {} ({} points), expected seq {next} ({points} points)",
                hdr.header.seq,
                len
            );
        }
        if next > s.warmup {
            h.record(t_recv.saturating_sub(hdr.header.t_send_ns).max(1))?;
        }
        ack.send(MsgHeader::new(0, next))?;
        next += 1;
    }
    wait_child(&mut peer)?;
    Ok(h)
}

fn wait_child(peer: &mut Child) -> Result<()> {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(status) = peer.try_wait()? {
            if !status.success() {
                bail!("latency peer failed: {status}");
            }
            return Ok(());
        }
        if Instant::now() > deadline {
            let _ = peer.kill();
            bail!("latency peer did not exit");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn as_bytes<T: Copy>(v: &[T]) -> &[u8] {
    // SAFETY: only used with #[repr(C)] plain-old-data message types without padding
    // (CloudHeader, Point3f); any byte pattern of them is readable.
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const u8, std::mem::size_of_val(v)) }
}

fn as_bytes_mut<T: Copy>(v: &mut [T]) -> &mut [u8] {
    // SAFETY: as in `as_bytes`; every byte pattern is a valid f32/u32/u64.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr() as *mut u8, std::mem::size_of_val(v)) }
}

fn socket_path() -> PathBuf {
    std::env::temp_dir().join(format!("{}.sock", bench_prefix()))
}

fn receive_uds(points: usize, s: &Settings) -> Result<Histogram<u64>> {
    let path = socket_path();
    let listener =
        UnixListener::bind(&path).with_context(|| format!("cannot bind {}", path.display()))?;
    let total = s.warmup + s.messages;
    let mut peer = spawn_peer(Mode::Uds, points, total, &path.display().to_string())?;
    listener.set_nonblocking(true)?;
    let deadline = Instant::now() + PEER_TIMEOUT;
    let mut stream = loop {
        match listener.accept() {
            Ok((stream, _)) => break stream,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock && Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(2))
            }
            Err(e) => {
                let _ = peer.kill();
                let _ = std::fs::remove_file(&path);
                bail!("latency peer did not connect: {e}");
            }
        }
    };
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(PEER_TIMEOUT))?;
    let mut h = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3)?;
    let mut hdr = [CloudHeader::default()];
    let mut buf = vec![Point3f::default(); points];
    for next in 1..=total {
        stream
            .read_exact(as_bytes_mut(&mut hdr))
            .context("reading from the latency peer")?;
        stream
            .read_exact(as_bytes_mut(&mut buf))
            .context("reading from the latency peer")?;
        let t_recv = monotonic_ns();
        if hdr[0].header.seq != next {
            bail!(
                "latency peer sent seq {}, expected {next}",
                hdr[0].header.seq
            );
        }
        if next > s.warmup {
            h.record(t_recv.saturating_sub(hdr[0].header.t_send_ns).max(1))?;
        }
        stream.write_all(&next.to_le_bytes())?;
    }
    wait_child(&mut peer)?;
    let _ = std::fs::remove_file(&path);
    Ok(h)
}

fn cloud(points: usize) -> Vec<Point3f> {
    (0..points)
        .map(|i| Point3f::new(i as f32 * 1e-4, 0.5, 0.25))
        .collect()
}

/// The sending side, run in its own process.
pub fn peer(mode: Mode, points: usize, messages: u64, endpoint: &str) -> Result<()> {
    let data = cloud(points);
    match mode {
        Mode::Uds => {
            let mut stream = UnixStream::connect(Path::new(endpoint))?;
            stream.set_read_timeout(Some(PEER_TIMEOUT))?;
            let mut ack = [0u8; 8];
            for seq in 1..=messages {
                let mut hdr = [CloudHeader {
                    header: MsgHeader::new(1, seq),
                    n_sampled: points as u32,
                    ..Default::default()
                }];
                hdr[0].header.stamp();
                stream.write_all(as_bytes(&hdr))?;
                stream.write_all(as_bytes(&data))?;
                stream.read_exact(&mut ack)?;
                if u64::from_le_bytes(ack) != seq {
                    bail!("bad ack");
                }
            }
        }
        Mode::IoxWait | Mode::IoxSpin => {
            let limits = PortLimits::default();
            let node = create_node::<ipc::Service>(&format!("{endpoint}/sender"))?;
            let tx = Outbox::<ipc::Service, [Point3f], CloudHeader>::slice(
                &node,
                &format!("{endpoint}/cloud"),
                &limits,
                points,
            )?;
            let ack = Inbox::<ipc::Service, MsgHeader, ()>::fixed(
                &node,
                &format!("{endpoint}/ack"),
                &limits,
            )?;
            let wait_ack = |expected: u64| -> Result<()> {
                let deadline = Instant::now() + PEER_TIMEOUT;
                loop {
                    if mode == Mode::IoxSpin {
                        while let Some(a) = ack.try_receive()? {
                            if a.seq == expected {
                                return Ok(());
                            }
                        }
                        std::hint::spin_loop();
                    } else if ack
                        .wait_for(Duration::from_millis(100), |a| {
                            (a.seq == expected).then_some(())
                        })
                        .is_ok()
                    {
                        return Ok(());
                    }
                    if Instant::now() > deadline {
                        bail!("no ack {expected} from the receiver");
                    }
                }
            };
            wait_ack(0)?;
            for seq in 1..=messages {
                let header = CloudHeader {
                    header: MsgHeader::new(1, seq),
                    n_sampled: points as u32,
                    ..Default::default()
                };
                let sample = tx
                    .publisher
                    .loan_slice_uninit(points)
                    .map_err(|e| anyhow::anyhow!("loan: {e:?}"))?;
                let mut sample = sample.write_from_slice(&data);
                *sample.user_header_mut() = header;
                sample.user_header_mut().header.stamp();
                sample.send().map_err(|e| anyhow::anyhow!("send: {e:?}"))?;
                if mode == Mode::IoxWait {
                    tx.notify()?;
                }
                wait_ack(seq)?;
            }
        }
    }
    Ok(())
}

/// Prints the latency table and the baseline / iceoryx2 ratios.
pub fn print_table(cells: &[Cell]) {
    println!("| transport | points | bytes | p50 µs | p90 µs | p99 µs | p99.9 µs | max µs |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for c in cells {
        println!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} |",
            c.mode.name(),
            c.points,
            c.bytes,
            c.p50_us,
            c.p90_us,
            c.p99_us,
            c.p999_us,
            c.max_us
        );
    }
    let ratios = ratios(cells);
    if !ratios.is_empty() {
        println!();
        println!(
            "| points | uds p50 / iox-wait p50 | uds p50 / iox-spin p50 | uds p99 / iox-wait p99 |"
        );
        println!("|---:|---:|---:|---:|");
        for r in ratios {
            let f = |v: Option<f64>| v.map(|v| format!("{v:.2}")).unwrap_or_else(|| "-".into());
            println!(
                "| {} | {} | {} | {} |",
                r.points,
                f(r.uds_over_wait_p50),
                f(r.uds_over_spin_p50),
                f(r.uds_over_wait_p99)
            );
        }
    }
}

/// Baseline / iceoryx2 ratios for one size.
#[derive(Debug, Clone, Serialize)]
pub struct Ratio {
    /// Points per message.
    pub points: usize,
    /// UDS p50 / iceoryx2 wait-mode p50.
    pub uds_over_wait_p50: Option<f64>,
    /// UDS p50 / iceoryx2 spin-mode p50.
    pub uds_over_spin_p50: Option<f64>,
    /// UDS p99 / iceoryx2 wait-mode p99.
    pub uds_over_wait_p99: Option<f64>,
}

/// Ratios of the baseline to iceoryx2 per size (where both were measured).
pub fn ratios(cells: &[Cell]) -> Vec<Ratio> {
    let mut sizes: Vec<usize> = cells.iter().map(|c| c.points).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let find = |m: Mode, p: usize| cells.iter().find(|c| c.mode == m && c.points == p);
    sizes
        .into_iter()
        .filter_map(|p| {
            let uds = find(Mode::Uds, p)?;
            let wait = find(Mode::IoxWait, p);
            let spin = find(Mode::IoxSpin, p);
            Some(Ratio {
                points: p,
                uds_over_wait_p50: wait.map(|w| uds.p50_us / w.p50_us),
                uds_over_spin_p50: spin.map(|s| uds.p50_us / s.p50_us),
                uds_over_wait_p99: wait.map(|w| uds.p99_us / w.p99_us),
            })
        })
        .collect()
}
