//! The svasim drive protocol, version 1: fixed-layout little-endian UDP datagrams with a
//! CRC-32, small enough for a microcontroller. `docs/driver-protocol.md` is the
//! specification; this module is its reference implementation (host and fake drive).
//!
//! ```text
//! header (20 bytes)
//!   0  u8[2] magic "SV"            4  u8  n_joints (1..=16)   8  u32 seq
//!   2  u8    version = 1           5  u8  flags              12  u64 t_us (sender clock)
//!   3  u8    kind (1 command,      6  u16 reserved = 0
//!             2 state, 3 hello)
//! command payload: per joint  u8 mode (0 short, 1 voltage, 2 current), u8[3] 0, f32 value
//! state payload:   u32 ack_seq, then per joint
//!                  i32 theta1_counts, i32 theta2_counts, u32 counts_per_rev,
//!                  f32 gage_nm, f32 current_a, f32 applied_vin_v, u8 joint_flags, u8[3] 0
//! hello payload:   none
//! trailer: u32 CRC-32 (IEEE 802.3) of every byte before it
//! ```

/// Protocol version carried in every packet.
pub const VERSION: u8 = 1;
/// The two magic bytes.
pub const MAGIC: [u8; 2] = *b"SV";
/// Bytes of the header.
pub const HEADER_LEN: usize = 20;
/// Bytes per joint in a command.
pub const COMMAND_JOINT_LEN: usize = 8;
/// Bytes per joint in a state.
pub const STATE_JOINT_LEN: usize = 28;
/// Most joints a packet carries.
pub const MAX_JOINTS: usize = 16;

/// Command flag: the motors are enabled (clear: the drive shorts them).
pub const FLAG_ENABLE: u8 = 0x01;
/// State flag: the drive is enabled.
pub const FLAG_ENABLED: u8 = 0x01;
/// State flag: the drive's own watchdog shorted the motors (no commands).
pub const FLAG_DRIVE_WATCHDOG: u8 = 0x02;
/// Joint flag: `gage_nm` is a reading.
pub const JOINT_GAGE: u8 = 0x01;
/// Joint flag: `current_a` is a reading.
pub const JOINT_CURRENT: u8 = 0x02;
/// Joint flag: the joint's amplifier reports a fault.
pub const JOINT_FAULT: u8 = 0x04;

/// Packet kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Host → drive: one command per joint.
    Command = 1,
    /// Drive → host: one sample per joint.
    State = 2,
    /// Host → drive: "who are you": the drive answers with a state, motors untouched.
    Hello = 3,
}

/// The common header.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Header {
    /// Packet kind.
    pub kind: Kind,
    /// Joints in the payload.
    pub n_joints: u8,
    /// Kind-specific flags.
    pub flags: u8,
    /// The sender's sequence number (increases by one per packet of this kind).
    pub seq: u32,
    /// The sender's clock when it sent, µs.
    pub t_us: u64,
}

/// Motor command modes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mode {
    /// Terminals shorted: the safe state.
    Short,
    /// Terminal voltage, V.
    Voltage(f32),
    /// Motor current, A.
    Current(f32),
}

/// One joint of a state packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateJoint {
    /// θ1 encoder count.
    pub theta1_counts: i32,
    /// θ2 encoder count.
    pub theta2_counts: i32,
    /// Counts per revolution of both encoders.
    pub counts_per_rev: u32,
    /// Torque gage, N·m (valid if `flags & JOINT_GAGE`).
    pub gage_nm: f32,
    /// Motor current, A (valid if `flags & JOINT_CURRENT`).
    pub current_a: f32,
    /// Applied terminal voltage, V.
    pub applied_vin_v: f32,
    /// `JOINT_*` flags.
    pub flags: u8,
}

/// A decoded packet.
#[derive(Debug, Clone, PartialEq)]
pub enum Packet {
    /// A command.
    Command {
        /// Header.
        header: Header,
        /// Per joint.
        modes: Vec<Mode>,
    },
    /// A state.
    State {
        /// Header.
        header: Header,
        /// The last command seq the drive applied.
        ack_seq: u32,
        /// Per joint.
        joints: Vec<StateJoint>,
    },
    /// A hello.
    Hello {
        /// Header.
        header: Header,
    },
}

impl Packet {
    /// The header.
    pub fn header(&self) -> &Header {
        match self {
            Packet::Command { header, .. }
            | Packet::State { header, .. }
            | Packet::Hello { header } => header,
        }
    }
}

/// Why a datagram is malformed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Malformed {
    /// Shorter than a header and trailer, or not the size its joint count implies.
    Length,
    /// Not "SV".
    Magic,
    /// Another protocol version.
    Version,
    /// Unknown kind.
    Kind,
    /// Zero or more than [`MAX_JOINTS`] joints.
    Joints,
    /// CRC mismatch.
    Crc,
    /// An unknown command mode or a non-finite value.
    Value,
}

impl Malformed {
    /// A name for counters.
    pub fn name(self) -> &'static str {
        match self {
            Malformed::Length => "length",
            Malformed::Magic => "magic",
            Malformed::Version => "version",
            Malformed::Kind => "kind",
            Malformed::Joints => "joints",
            Malformed::Crc => "crc",
            Malformed::Value => "value",
        }
    }
}

/// CRC-32 (IEEE 802.3: reflected polynomial 0xEDB88320, initial value and final XOR
/// 0xFFFFFFFF), bitwise — eight shifts per byte, no table, as a microcontroller would do it.
pub fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            let mask = (crc & 1).wrapping_neg();
            crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
        }
    }
    !crc
}

fn put_header(buf: &mut Vec<u8>, h: &Header) {
    buf.extend_from_slice(&MAGIC);
    buf.push(VERSION);
    buf.push(h.kind as u8);
    buf.push(h.n_joints);
    buf.push(h.flags);
    buf.extend_from_slice(&0u16.to_le_bytes());
    buf.extend_from_slice(&h.seq.to_le_bytes());
    buf.extend_from_slice(&h.t_us.to_le_bytes());
}

fn finish(mut buf: Vec<u8>) -> Vec<u8> {
    let crc = crc32(&buf);
    buf.extend_from_slice(&crc.to_le_bytes());
    buf
}

/// Encodes a packet (the header's kind and joint count are taken from the payload).
pub fn encode(p: &Packet) -> Vec<u8> {
    let mut buf = Vec::with_capacity(HEADER_LEN + 4 + STATE_JOINT_LEN * MAX_JOINTS + 4);
    match p {
        Packet::Command { header, modes } => {
            put_header(
                &mut buf,
                &Header {
                    kind: Kind::Command,
                    n_joints: modes.len() as u8,
                    ..*header
                },
            );
            for m in modes {
                let (code, v) = match *m {
                    Mode::Short => (0u8, 0.0f32),
                    Mode::Voltage(v) => (1, v),
                    Mode::Current(a) => (2, a),
                };
                buf.extend_from_slice(&[code, 0, 0, 0]);
                buf.extend_from_slice(&v.to_le_bytes());
            }
        }
        Packet::State {
            header,
            ack_seq,
            joints,
        } => {
            put_header(
                &mut buf,
                &Header {
                    kind: Kind::State,
                    n_joints: joints.len() as u8,
                    ..*header
                },
            );
            buf.extend_from_slice(&ack_seq.to_le_bytes());
            for j in joints {
                buf.extend_from_slice(&j.theta1_counts.to_le_bytes());
                buf.extend_from_slice(&j.theta2_counts.to_le_bytes());
                buf.extend_from_slice(&j.counts_per_rev.to_le_bytes());
                buf.extend_from_slice(&j.gage_nm.to_le_bytes());
                buf.extend_from_slice(&j.current_a.to_le_bytes());
                buf.extend_from_slice(&j.applied_vin_v.to_le_bytes());
                buf.extend_from_slice(&[j.flags, 0, 0, 0]);
            }
        }
        Packet::Hello { header } => put_header(
            &mut buf,
            &Header {
                kind: Kind::Hello,
                ..*header
            },
        ),
    }
    finish(buf)
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

fn f32_at(b: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

/// Decodes and checks a datagram.
pub fn decode(b: &[u8]) -> Result<Packet, Malformed> {
    if b.len() < HEADER_LEN + 4 {
        return Err(Malformed::Length);
    }
    if b[0..2] != MAGIC {
        return Err(Malformed::Magic);
    }
    if b[2] != VERSION {
        return Err(Malformed::Version);
    }
    let n = b[4] as usize;
    let kind = match b[3] {
        1 => Kind::Command,
        2 => Kind::State,
        3 => Kind::Hello,
        _ => return Err(Malformed::Kind),
    };
    if kind != Kind::Hello && (n == 0 || n > MAX_JOINTS) {
        return Err(Malformed::Joints);
    }
    let expected = match kind {
        Kind::Command => HEADER_LEN + COMMAND_JOINT_LEN * n + 4,
        Kind::State => HEADER_LEN + 4 + STATE_JOINT_LEN * n + 4,
        Kind::Hello => HEADER_LEN + 4,
    };
    if b.len() != expected {
        return Err(Malformed::Length);
    }
    let body = &b[..b.len() - 4];
    if crc32(body) != u32_at(b, b.len() - 4) {
        return Err(Malformed::Crc);
    }
    let header = Header {
        kind,
        n_joints: b[4],
        flags: b[5],
        seq: u32_at(b, 8),
        t_us: u64::from_le_bytes(b[12..20].try_into().expect("8 bytes")),
    };
    match kind {
        Kind::Hello => Ok(Packet::Hello { header }),
        Kind::Command => {
            let mut modes = Vec::with_capacity(n);
            for j in 0..n {
                let o = HEADER_LEN + COMMAND_JOINT_LEN * j;
                let v = f32_at(b, o + 4);
                if !v.is_finite() {
                    return Err(Malformed::Value);
                }
                modes.push(match b[o] {
                    0 => Mode::Short,
                    1 => Mode::Voltage(v),
                    2 => Mode::Current(v),
                    _ => return Err(Malformed::Value),
                });
            }
            Ok(Packet::Command { header, modes })
        }
        Kind::State => {
            let ack_seq = u32_at(b, HEADER_LEN);
            let mut joints = Vec::with_capacity(n);
            for j in 0..n {
                let o = HEADER_LEN + 4 + STATE_JOINT_LEN * j;
                let sj = StateJoint {
                    theta1_counts: u32_at(b, o) as i32,
                    theta2_counts: u32_at(b, o + 4) as i32,
                    counts_per_rev: u32_at(b, o + 8),
                    gage_nm: f32_at(b, o + 12),
                    current_a: f32_at(b, o + 16),
                    applied_vin_v: f32_at(b, o + 20),
                    flags: b[o + 24],
                };
                if sj.counts_per_rev == 0 {
                    return Err(Malformed::Value);
                }
                joints.push(sj);
            }
            Ok(Packet::State {
                header,
                ack_seq,
                joints,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_check_value() {
        // The standard check value of CRC-32/ISO-HDLC.
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    fn state() -> Packet {
        Packet::State {
            header: Header {
                kind: Kind::State,
                n_joints: 2,
                flags: FLAG_ENABLED,
                seq: 77,
                t_us: 1_234_567,
            },
            ack_seq: 76,
            joints: vec![
                StateJoint {
                    theta1_counts: -5,
                    theta2_counts: 123_456,
                    counts_per_rev: 1 << 20,
                    gage_nm: 0.0125,
                    current_a: f32::NAN,
                    applied_vin_v: 4.5,
                    flags: JOINT_GAGE,
                };
                2
            ],
        }
    }

    #[test]
    fn round_trips_and_sizes() {
        let b = encode(&state());
        assert_eq!(b.len(), HEADER_LEN + 4 + 2 * STATE_JOINT_LEN + 4);
        // NaN != NaN, so compare the re-encoding.
        assert_eq!(encode(&decode(&b).unwrap()), b);
        let c = Packet::Command {
            header: Header {
                kind: Kind::Command,
                n_joints: 1,
                flags: FLAG_ENABLE,
                seq: 9,
                t_us: 42,
            },
            modes: vec![Mode::Voltage(-3.25)],
        };
        let b = encode(&c);
        assert_eq!(b.len(), 32);
        assert_eq!(decode(&b).unwrap(), c);
    }

    #[test]
    fn every_kind_of_damage_is_named() {
        let good = encode(&state());
        let mut crc = good.clone();
        crc[30] ^= 0x40;
        assert_eq!(decode(&crc), Err(Malformed::Crc));
        assert_eq!(decode(&good[..good.len() - 1]), Err(Malformed::Length));
        let mut v = good.clone();
        v[2] = 2;
        assert_eq!(decode(&v), Err(Malformed::Version));
        let mut m = good.clone();
        m[0] = b'X';
        assert_eq!(decode(&m), Err(Malformed::Magic));
        let mut k = good.clone();
        k[3] = 9;
        assert_eq!(decode(&k), Err(Malformed::Kind));
        assert_eq!(decode(&[0u8; 5]), Err(Malformed::Length));
    }
}
