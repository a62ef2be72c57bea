//! A real drive on the network, over the svasim drive protocol ([`super::protocol`],
//! `docs/driver-protocol.md`).
//!
//! The drive is the clock: it samples and sends a state packet every control period, and
//! applies the latest command it has received at its next period. `read` therefore waits
//! for the next state packet — up to 1.5 periods after the previous one — which paces the
//! loop in real time; with nothing fresh by then it repeats the last sample with
//! `fresh = false` and the safety layer's watchdog takes over.
//!
//! Every datagram is checked and counted. Dropped are: packets from any address other than
//! the configured drive (another port on the same host is another address); malformed ones
//! (length, magic, version, kind, joint count, CRC, values); duplicated (the sequence
//! number already accepted) and out-of-order ones (older); and stale ones — in order, but
//! sampled more than `stale_after_periods` periods before they arrived, judged against the
//! least-delayed packet seen so far (the clock offset between drive and host is estimated
//! as the minimum of arrival − sample time, allowed to creep up by 1000 ppm for drift).
//!
//! The socket binds to loopback (127.0.0.1, any port) unless told otherwise: reaching a
//! drive on a real network is an explicit choice (`svasim drive --bind`).

use super::protocol::{self, Header, Kind, Mode, Packet, FLAG_ENABLE};
use super::report::{DriverReport, HardwareReport, UdpReport};
use super::{DriverError, Hardware, JointCommand, JointMeasurement, Measurement};
use std::collections::BTreeMap;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// The longest sleep while waiting for a packet.
pub const POLL_SLICE: Duration = Duration::from_micros(100);

/// How to reach the drive.
#[derive(Debug, Clone, PartialEq)]
pub struct UdpConfig {
    /// The drive's address; packets from anywhere else are dropped.
    pub peer: SocketAddr,
    /// Local address to bind.
    pub bind: SocketAddr,
    /// The control period the drive runs at, s.
    pub period_s: f64,
    /// A state sampled more than this many periods before it arrived is stale.
    pub stale_after_periods: u32,
    /// Joint names, in packet order.
    pub joint_names: Vec<String>,
}

/// Packet counters.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UdpCounters {
    /// Datagrams received.
    pub received: u64,
    /// Accepted as fresh samples.
    pub accepted: u64,
    /// From an address other than the drive.
    pub foreign: u64,
    /// Malformed, by reason.
    pub malformed: BTreeMap<&'static str, u64>,
    /// Sequence number already accepted.
    pub duplicate: u64,
    /// Older sequence number than one accepted.
    pub out_of_order: u64,
    /// Sampled too long before arrival.
    pub stale: u64,
    /// Valid but not a state packet, or for another joint count.
    pub unexpected: u64,
    /// Reads that found nothing fresh in time.
    pub missed_reads: u64,
    /// Command packets sent.
    pub commands_sent: u64,
}

impl UdpCounters {
    /// All malformed packets.
    pub fn malformed_total(&self) -> u64 {
        self.malformed.values().sum()
    }
}

/// The udp hardware.
pub struct UdpHardware {
    config: UdpConfig,
    socket: Option<UdpSocket>,
    epoch: Instant,
    last: Option<Measurement>,
    last_seq: Option<u32>,
    last_fresh_at: Option<Instant>,
    offset_s: Option<f64>,
    unwrap: Vec<[(i32, i64); 2]>,
    command_seq: u32,
    counters: UdpCounters,
    first_fresh: Option<Instant>,
    last_fresh_wall: Option<Instant>,
    /// Whether the loop's thread got its raised priority.
    favoured: bool,
}

impl UdpHardware {
    /// A driver for the drive at `config.peer` (nothing is opened until configure).
    pub fn new(config: UdpConfig) -> Self {
        let n = config.joint_names.len();
        UdpHardware {
            config,
            socket: None,
            epoch: Instant::now(),
            last: None,
            last_seq: None,
            last_fresh_at: None,
            offset_s: None,
            unwrap: vec![[(0, 0); 2]; n],
            command_seq: 0,
            counters: UdpCounters::default(),
            first_fresh: None,
            last_fresh_wall: None,
            favoured: false,
        }
    }

    /// The packet counters so far.
    pub fn counters(&self) -> &UdpCounters {
        &self.counters
    }

    /// The bound local address (after configure).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.as_ref().and_then(|s| s.local_addr().ok())
    }

    fn err(&self, why: impl std::fmt::Display) -> DriverError {
        DriverError::hardware(&self.name(), why)
    }

    fn now_us(&self) -> u64 {
        self.epoch.elapsed().as_micros() as u64
    }

    /// Checks one datagram from `from`; returns the measurement if it is a fresh sample.
    fn accept(&mut self, buf: &[u8], from: SocketAddr, arrived: Instant) -> Option<Measurement> {
        self.counters.received += 1;
        if from != self.config.peer {
            self.counters.foreign += 1;
            return None;
        }
        let packet = match protocol::decode(buf) {
            Ok(p) => p,
            Err(m) => {
                *self.counters.malformed.entry(m.name()).or_default() += 1;
                return None;
            }
        };
        let Packet::State { header, joints, .. } = packet else {
            self.counters.unexpected += 1;
            return None;
        };
        if joints.len() != self.config.joint_names.len() {
            self.counters.unexpected += 1;
            return None;
        }
        if let Some(last) = self.last_seq {
            // Wrapping comparison, so a drive may run past 2^32 packets.
            let d = header.seq.wrapping_sub(last) as i32;
            if d == 0 {
                self.counters.duplicate += 1;
                return None;
            }
            if d < 0 {
                self.counters.out_of_order += 1;
                return None;
            }
        }
        let arrival_s = arrived.duration_since(self.epoch).as_secs_f64();
        let t_s = header.t_us as f64 * 1e-6;
        let offset = arrival_s - t_s;
        if let Some(best) = self.offset_s {
            let age = offset - best;
            if age > self.config.stale_after_periods as f64 * self.config.period_s {
                self.counters.stale += 1;
                return None;
            }
        }
        let creep = 1e-3 * self.config.period_s;
        self.offset_s = Some(self.offset_s.map_or(offset, |b| (b + creep).min(offset)));
        self.last_seq = Some(header.seq);
        self.counters.accepted += 1;
        let first = self.last.is_none();
        let measured: Vec<JointMeasurement> = joints
            .iter()
            .enumerate()
            .map(|(j, sj)| {
                let q = std::f64::consts::TAU / sj.counts_per_rev as f64;
                // Encoder counts are unwrapped into 64 bits, so i32 wrap-around is harmless.
                let mut angle = |e: usize, c: i32| {
                    let (prev, acc) = &mut self.unwrap[j][e];
                    if first {
                        *acc = c as i64;
                    } else {
                        *acc += c.wrapping_sub(*prev) as i64;
                    }
                    *prev = c;
                    *acc as f64 * q
                };
                let theta1 = angle(0, sj.theta1_counts);
                let theta2 = angle(1, sj.theta2_counts);
                JointMeasurement {
                    theta1_rad: theta1,
                    theta2_rad: theta2,
                    gage_nm: (sj.flags & protocol::JOINT_GAGE != 0).then_some(sj.gage_nm as f64),
                    current_a: (sj.flags & protocol::JOINT_CURRENT != 0)
                        .then_some(sj.current_a as f64),
                    applied_vin_v: Some(sj.applied_vin_v as f64),
                }
            })
            .collect();
        Some(Measurement {
            t_s,
            seq: header.seq as u64,
            fresh: true,
            joints: measured,
        })
    }

    /// Receives until a fresh sample arrives or `deadline` passes; returns the newest
    /// fresh sample, draining anything already queued.
    ///
    /// The socket is non-blocking and the wait is slept in slices of at most 100 µs:
    /// a socket receive timeout is counted in kernel ticks (4 ms at HZ = 250), far too
    /// coarse for a 1 ms period, while a sleep is timed to tens of microseconds.
    fn receive_until(&mut self, deadline: Instant) -> Result<Option<Measurement>, DriverError> {
        let mut buf = [0u8; 1024];
        let mut fresh = None;
        loop {
            let sock = self
                .socket
                .as_ref()
                .ok_or_else(|| self.err("not configured"))?;
            match sock.recv_from(&mut buf) {
                Ok((len, from)) => {
                    let arrived = Instant::now();
                    if let Some(m) = self.accept(&buf[..len], from, arrived) {
                        self.last_fresh_at = Some(arrived);
                        fresh = Some(m);
                    }
                    continue; // drain the queue
                }
                Err(e)
                    if e.kind() == std::io::ErrorKind::WouldBlock
                        || e.kind() == std::io::ErrorKind::TimedOut
                        // On Linux a send to a closed port shows up on the next receive;
                        // the drive is silent, which the watchdog handles.
                        || e.kind() == std::io::ErrorKind::ConnectionRefused => {}
                Err(e) => return Err(self.err(format!("receive failed: {e}"))),
            }
            let now = Instant::now();
            if fresh.is_some() || now >= deadline {
                return Ok(fresh);
            }
            std::thread::sleep((deadline - now).min(POLL_SLICE));
        }
    }

    fn send(&mut self, packet: &Packet) -> Result<(), DriverError> {
        let bytes = protocol::encode(packet);
        let sock = self
            .socket
            .as_ref()
            .ok_or_else(|| self.err("not configured"))?;
        match sock.send_to(&bytes, self.config.peer) {
            Ok(_) => Ok(()),
            // A drive that went away: its absence is the watchdog's business, not an error.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(self.err(format!("send failed: {e}"))),
        }
    }

    fn header(&mut self, kind: Kind, flags: u8) -> Header {
        self.command_seq = self.command_seq.wrapping_add(1);
        Header {
            kind,
            n_joints: self.config.joint_names.len() as u8,
            flags,
            seq: self.command_seq,
            t_us: self.now_us(),
        }
    }

    fn send_modes(&mut self, modes: Vec<Mode>, flags: u8) -> Result<(), DriverError> {
        let header = self.header(Kind::Command, flags);
        self.counters.commands_sent += 1;
        self.send(&Packet::Command { header, modes })
    }
}

impl Hardware for UdpHardware {
    fn name(&self) -> String {
        format!("udp://{}", self.config.peer)
    }

    fn joint_names(&self) -> Vec<String> {
        self.config.joint_names.clone()
    }

    fn on_configure(&mut self) -> Result<(), DriverError> {
        let n = self.config.joint_names.len();
        if n == 0 || n > protocol::MAX_JOINTS {
            return Err(self.err(format!(
                "the protocol carries 1 to {} joints, not {n}",
                protocol::MAX_JOINTS
            )));
        }
        let sock = UdpSocket::bind(self.config.bind)
            .map_err(|e| self.err(format!("cannot bind {}: {e}", self.config.bind)))?;
        sock.set_nonblocking(true).map_err(|e| self.err(e))?;
        self.socket = Some(sock);
        self.epoch = Instant::now();
        // Hello until the drive answers with a state for our joint count (≤ 0.5 s).
        for _ in 0..10 {
            let header = self.header(Kind::Hello, 0);
            self.send(&Packet::Hello { header })?;
            let deadline = Instant::now() + Duration::from_millis(50);
            if let Some(m) = self.receive_until(deadline)? {
                self.last = Some(m);
                return Ok(());
            }
        }
        Err(self.err(format!(
            "no valid state packet from the drive within 0.5 s ({} datagrams received, {} malformed, {} from other addresses)",
            self.counters.received,
            self.counters.malformed_total(),
            self.counters.foreign
        )))
    }

    fn on_activate(&mut self) -> Result<(), DriverError> {
        self.favoured = super::favour_this_thread();
        Ok(())
    }

    fn read(&mut self) -> Result<Measurement, DriverError> {
        let period = Duration::from_secs_f64(self.config.period_s);
        let now = Instant::now();
        let deadline = self
            .last_fresh_at
            .map_or(now + period, |t| t + period + period / 2)
            .max(now + period / 10);
        match self.receive_until(deadline)? {
            Some(m) => {
                let now = Instant::now();
                self.first_fresh.get_or_insert(now);
                self.last_fresh_wall = Some(now);
                self.last = Some(m.clone());
                Ok(m)
            }
            None => {
                self.counters.missed_reads += 1;
                let last = self.last.clone().ok_or_else(|| self.err("no sample yet"))?;
                Ok(Measurement {
                    fresh: false,
                    ..last
                })
            }
        }
    }

    fn write(&mut self, commands: &[JointCommand]) -> Result<(), DriverError> {
        let modes = commands
            .iter()
            .map(|c| match *c {
                JointCommand::Voltage(0.0) => Mode::Short,
                JointCommand::Voltage(v) => Mode::Voltage(v as f32),
                JointCommand::Current(a) => Mode::Current(a as f32),
            })
            .collect();
        self.send_modes(modes, FLAG_ENABLE)
    }

    fn on_deactivate(&mut self) -> Result<(), DriverError> {
        // The safe state has been written; repeat it with the enable flag cleared, a few
        // times in case of loss (the drive's own watchdog is the last line).
        let n = self.config.joint_names.len();
        for _ in 0..3 {
            self.send_modes(vec![Mode::Short; n], 0)?;
        }
        Ok(())
    }

    fn report(&self) -> HardwareReport {
        let c = &self.counters;
        let rate = match (self.first_fresh, self.last_fresh_wall) {
            (Some(a), Some(b)) if b > a && c.accepted > 1 => {
                (c.accepted - 1) as f64 / (b - a).as_secs_f64()
            }
            _ => 0.0,
        };
        HardwareReport {
            driver: Some(DriverReport::Udp(UdpReport {
                peer: self.config.peer.to_string(),
                local: self.local_addr().map(|a| a.to_string()),
                received: c.received,
                accepted: c.accepted,
                foreign: c.foreign,
                malformed: c
                    .malformed
                    .iter()
                    .map(|(k, v)| (k.to_string(), *v))
                    .collect(),
                malformed_total: c.malformed_total(),
                duplicate: c.duplicate,
                out_of_order: c.out_of_order,
                stale: c.stale,
                unexpected: c.unexpected,
                missed_reads: c.missed_reads,
                commands_sent: c.commands_sent,
                fresh_sample_rate_hz: rate,
                raised_priority: self.favoured,
            })),
            safety: None,
        }
    }
}
