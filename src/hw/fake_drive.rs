//! A fake drive: the drive side of the protocol on a UDP socket, simulating the scenario's
//! arm and SVAs with svasim's own model, so the whole network chain is tested without
//! hardware (`svasim fake-drive`, and the udp tests).
//!
//! It behaves like the microcontroller `docs/driver-protocol.md` describes: every control
//! period, on its own clock, it samples the simulated encoders (quantised to
//! `counts_per_rev`), the damper torque as a gage reading, the current and the applied
//! voltage, and sends a state packet to its host; it applies the newest valid command it
//! has received at the start of the next period (zero-order hold); without a fresh command
//! for `watchdog_periods` periods, or with the enable flag clear, it shorts the motors.
//! Its host is the first address that says hello; datagrams from anyone else are ignored.
//!
//! For tests it can misbehave on purpose ([`FakeFaults`]): go silent, or send malformed,
//! duplicated, out-of-order, stale or foreign (another port) packets beside the normal
//! ones.

use super::protocol::{self, Header, Kind, Mode, Packet, StateJoint};
use super::simulated::{SimHardware, SimSensors};
use super::{Driver, DriverError, JointCommand};
use crate::scenario::Scenario;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Misbehaviour to inject, by state packet index (0-based count of periods).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FakeFaults {
    /// Stop sending states from this period on (keep simulating and listening).
    pub mute_from: Option<u64>,
    /// Periods after which a copy with a corrupted CRC is also sent.
    pub corrupt_at: Vec<u64>,
    /// Periods after which a copy of a wrong protocol version is also sent.
    pub wrong_version_at: Vec<u64>,
    /// Periods after which a truncated copy is also sent.
    pub truncated_at: Vec<u64>,
    /// Periods after which the same packet is sent again (a duplicate / replay).
    pub duplicate_at: Vec<u64>,
    /// Periods after which the packet of two periods earlier is sent again.
    pub out_of_order_at: Vec<u64>,
    /// Periods after which a valid packet with the next sequence number but a sample time
    /// ten periods old is sent (a stale sample).
    pub stale_at: Vec<u64>,
    /// Periods after which a valid-looking packet is sent from another local port.
    pub foreign_at: Vec<u64>,
}

/// Settings of a fake drive.
#[derive(Debug, Clone)]
pub struct FakeDriveConfig {
    /// The arm and actuators it simulates (its `dt_s` is the drive's period).
    pub scenario: Scenario,
    /// Where it listens.
    pub listen: SocketAddr,
    /// Encoder counts per revolution it reports.
    pub counts_per_rev: u32,
    /// Periods without a command before it shorts the motors itself.
    pub watchdog_periods: u32,
    /// Stop after this many periods (`None`: until stopped).
    pub max_periods: Option<u64>,
    /// Faults to inject.
    pub faults: FakeFaults,
}

/// What the fake drive saw and did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FakeDriveReport {
    /// Periods run.
    pub periods: u64,
    /// State packets sent (normal ones).
    pub states_sent: u64,
    /// Valid commands received from the host.
    pub commands_received: u64,
    /// Datagrams ignored (malformed, or not from the host).
    pub ignored: u64,
    /// When the last normal state packet was sent, s since start.
    pub last_state_sent_s: Option<f64>,
    /// Arrival of each valid command, s since start, with its modes.
    pub commands: Vec<(f64, Vec<Mode>)>,
    /// Periods in which its own watchdog had the motors shorted.
    pub drive_watchdog_periods: u64,
    /// The achieved period: mean interval between state packets, s.
    pub mean_period_s: f64,
}

/// A fake drive running on its own thread.
pub struct FakeDriveHandle {
    /// The address it listens on.
    pub addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<FakeDriveReport, DriverError>>>,
}

impl FakeDriveHandle {
    /// Stops the drive and returns its report.
    pub fn stop(mut self) -> Result<FakeDriveReport, DriverError> {
        self.stop.store(true, Ordering::SeqCst);
        self.join()
    }

    fn join(&mut self) -> Result<FakeDriveReport, DriverError> {
        match self.thread.take() {
            Some(t) => t
                .join()
                .unwrap_or_else(|_| Err(DriverError::hardware("fake-drive", "thread panicked"))),
            None => Err(DriverError::hardware("fake-drive", "already stopped")),
        }
    }
}

impl Drop for FakeDriveHandle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if self.thread.is_some() {
            let _ = self.join();
        }
    }
}

/// Binds the socket and starts the drive on a thread (`listen` may use port 0).
pub fn spawn(config: FakeDriveConfig) -> Result<FakeDriveHandle, DriverError> {
    let socket = UdpSocket::bind(config.listen).map_err(|e| {
        DriverError::hardware("fake-drive", format!("cannot bind {}: {e}", config.listen))
    })?;
    let addr = socket
        .local_addr()
        .map_err(|e| DriverError::hardware("fake-drive", e))?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let thread = std::thread::spawn(move || run_on(socket, config, &flag));
    Ok(FakeDriveHandle {
        addr,
        stop,
        thread: Some(thread),
    })
}

/// Runs the drive on the calling thread until `stop` is set or `max_periods` pass.
pub fn run(config: FakeDriveConfig, stop: &AtomicBool) -> Result<FakeDriveReport, DriverError> {
    let socket = UdpSocket::bind(config.listen).map_err(|e| {
        DriverError::hardware("fake-drive", format!("cannot bind {}: {e}", config.listen))
    })?;
    run_on(socket, config, stop)
}

fn counts(theta: f64, cpr: u32) -> i32 {
    // The simulated encoder is already quantised; rounding recovers its integer count.
    // Wrapping into i32 is the protocol's (the host unwraps).
    (theta / (std::f64::consts::TAU / cpr as f64)).round() as i64 as i32
}

fn run_on(
    socket: UdpSocket,
    config: FakeDriveConfig,
    stop: &AtomicBool,
) -> Result<FakeDriveReport, DriverError> {
    let e = |why: std::io::Error| DriverError::hardware("fake-drive", why);
    socket.set_nonblocking(true).map_err(e)?;
    let scn = &config.scenario;
    let n = scn.joints.len();
    let period = Duration::from_secs_f64(scn.dt_s);
    let sensors = SimSensors {
        encoder_counts_per_rev: Some(config.counts_per_rev),
        gage_noise_nm: scn.drive.gage_noise_nm,
        noise_seed: scn.drive.noise_seed,
    };
    let mut sim = Driver::new(Box::new(SimHardware::new(scn.clone(), sensors)));
    sim.configure()?;
    let mut session = sim.activate()?;
    let foreign = if config.faults.foreign_at.is_empty() {
        None
    } else {
        Some(UdpSocket::bind((config.listen.ip(), 0)).map_err(e)?)
    };

    // Best effort, like the host's loop: see `favour_this_thread`.
    super::favour_this_thread();
    let start = Instant::now();
    let mut report = FakeDriveReport::default();
    let mut host: Option<SocketAddr> = None;
    let mut applied = vec![JointCommand::SAFE; n];
    let mut pending: Option<(u32, Vec<Mode>, bool)> = None;
    let mut last_cmd_seq: Option<u32> = None;
    let mut ack_seq = 0u32;
    let mut since_command: u32 = u32::MAX / 2;
    let mut seq: u32 = 0;
    let mut history: Vec<Vec<u8>> = Vec::new();
    let mut buf = [0u8; 1024];
    let mut first_sent: Option<Instant> = None;
    let mut last_sent: Option<Instant> = None;

    let mut next = start;
    let mut k: u64 = 0;
    while !stop.load(Ordering::SeqCst) && config.max_periods.is_none_or(|m| k < m) {
        // Listen until the next period boundary, recording every command as it arrives
        // (non-blocking, sleeping in slices: see `udp::POLL_SLICE`).
        loop {
            match socket.recv_from(&mut buf) {
                Ok((len, from)) => {
                    match protocol::decode(&buf[..len]) {
                        Ok(Packet::Hello { .. }) if host.is_none() || host == Some(from) => {
                            host = Some(from);
                        }
                        Ok(Packet::Command { header, modes })
                            if host == Some(from) && modes.len() == n =>
                        {
                            let newer =
                                last_cmd_seq.is_none_or(|l| header.seq.wrapping_sub(l) as i32 > 0);
                            if newer {
                                last_cmd_seq = Some(header.seq);
                                report.commands_received += 1;
                                report
                                    .commands
                                    .push((start.elapsed().as_secs_f64(), modes.clone()));
                                pending = Some((
                                    header.seq,
                                    modes,
                                    header.flags & protocol::FLAG_ENABLE != 0,
                                ));
                            } else {
                                report.ignored += 1;
                            }
                        }
                        _ => report.ignored += 1,
                    }
                    continue;
                }
                Err(err)
                    if err.kind() == std::io::ErrorKind::WouldBlock
                        || err.kind() == std::io::ErrorKind::TimedOut
                        || err.kind() == std::io::ErrorKind::ConnectionRefused => {}
                Err(err) => return Err(e(err)),
            }
            let now = Instant::now();
            if now >= next {
                break;
            }
            std::thread::sleep((next - now).min(super::udp::POLL_SLICE));
        }

        // Apply the newest command (zero-order hold), or short the motors.
        let mut watchdog = false;
        match pending.take() {
            Some((s, modes, enabled)) => {
                ack_seq = s;
                since_command = 0;
                applied = modes
                    .iter()
                    .map(|m| match (*m, enabled) {
                        (_, false) | (Mode::Short, _) => JointCommand::SAFE,
                        (Mode::Voltage(v), true) => JointCommand::Voltage(v as f64),
                        (Mode::Current(a), true) => JointCommand::Current(a as f64),
                    })
                    .collect();
            }
            None => {
                since_command = since_command.saturating_add(1);
                if since_command >= config.watchdog_periods {
                    applied = vec![JointCommand::SAFE; n];
                    watchdog = true;
                    report.drive_watchdog_periods += 1;
                }
            }
        }

        // Sample at the period boundary and report.
        let m = session.read()?;
        let t_us = start.elapsed().as_micros() as u64;
        let header = |seq: u32, t_us: u64| Header {
            kind: Kind::State,
            n_joints: n as u8,
            flags: protocol::FLAG_ENABLED
                | if watchdog {
                    protocol::FLAG_DRIVE_WATCHDOG
                } else {
                    0
                },
            seq,
            t_us,
        };
        let joints: Vec<StateJoint> = m
            .joints
            .iter()
            .map(|jm| StateJoint {
                theta1_counts: counts(jm.theta1_rad, config.counts_per_rev),
                theta2_counts: counts(jm.theta2_rad, config.counts_per_rev),
                counts_per_rev: config.counts_per_rev,
                gage_nm: jm.gage_nm.unwrap_or(0.0) as f32,
                current_a: jm.current_a.unwrap_or(0.0) as f32,
                applied_vin_v: jm.applied_vin_v.unwrap_or(0.0) as f32,
                flags: if jm.gage_nm.is_some() {
                    protocol::JOINT_GAGE
                } else {
                    0
                } | if jm.current_a.is_some() {
                    protocol::JOINT_CURRENT
                } else {
                    0
                },
            })
            .collect();
        let state = |seq: u32, t_us: u64| {
            protocol::encode(&Packet::State {
                header: header(seq, t_us),
                ack_seq,
                joints: joints.clone(),
            })
        };
        let muted = config.faults.mute_from.is_some_and(|f| k >= f);
        if let (Some(to), false) = (host, muted) {
            let bytes = state(seq, t_us);
            let send = |b: &[u8]| match socket.send_to(b, to) {
                Ok(_) => Ok(()),
                Err(err) if err.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
                Err(err) => Err(e(err)),
            };
            send(&bytes)?;
            let now = Instant::now();
            first_sent.get_or_insert(now);
            last_sent = Some(now);
            report.states_sent += 1;
            report.last_state_sent_s = Some(start.elapsed().as_secs_f64());
            let f = &config.faults;
            if f.corrupt_at.contains(&k) {
                let mut b = bytes.clone();
                b[HEADER_BYTE_TO_FLIP] ^= 0x10;
                send(&b)?;
            }
            if f.wrong_version_at.contains(&k) {
                let mut b = bytes.clone();
                b[2] = protocol::VERSION + 1;
                send(&b)?;
            }
            if f.truncated_at.contains(&k) {
                send(&bytes[..bytes.len() - 5])?;
            }
            if f.duplicate_at.contains(&k) {
                send(&bytes)?;
            }
            if f.out_of_order_at.contains(&k) && history.len() >= 2 {
                send(&history[history.len() - 2])?;
            }
            if f.stale_at.contains(&k) {
                seq = seq.wrapping_add(1);
                let old = t_us.saturating_sub(10 * period.as_micros() as u64);
                send(&state(seq, old))?;
            }
            if let (true, Some(fs)) = (f.foreign_at.contains(&k), &foreign) {
                // The next sequence number and a current time: only the address is wrong.
                let _ = fs.send_to(&state(seq.wrapping_add(1), t_us), to);
            }
            history.push(bytes);
            if history.len() > 4 {
                history.remove(0);
            }
            seq = seq.wrapping_add(1);
        }

        session.write(&applied)?;
        k += 1;
        report.periods = k;
        next += period;
        // A drive that fell behind (a loaded machine) resynchronises rather than bursting.
        let now = Instant::now();
        if now > next + period * 5 {
            next = now;
        }
    }
    session.deactivate()?;
    if let (Some(a), Some(b)) = (first_sent, last_sent) {
        if report.states_sent > 1 {
            report.mean_period_s = (b - a).as_secs_f64() / (report.states_sent - 1) as f64;
        }
    }
    Ok(report)
}

/// A byte inside the first joint's θ1 count: flipping it breaks the CRC only.
const HEADER_BYTE_TO_FLIP: usize = protocol::HEADER_LEN + 5;
