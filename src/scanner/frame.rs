//! Binary point frames: header, polar points in fixed-point units, CRC-32C.

/// Marks the start of a frame; 0xFE never begins an ASCII line.
pub const SYNC: [u8; 2] = [0xFE, 0x4E];
pub const VERSION: u8 = 1;
pub const HEADER: usize = 24;
pub const POINT: usize = 16;
pub const MAX_POINTS: usize = 4096;
pub const MAX_FRAME: usize = HEADER + POINT * MAX_POINTS + 4;

/// Angle unit: 2π / 2³² radians.
pub const ANGLE_UNIT: f64 = std::f64::consts::TAU / 4_294_967_296.0;
/// Distance unit: 0.1 mm.
pub const DISTANCE_UNIT: f64 = 1e-4;

const NO_RETURN: u8 = 1;

/// One measurement as the instrument reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FramePoint {
    /// Horizontal circle reading, radians, clockwise.
    pub hz: f64,
    /// Zenith angle, radians.
    pub v: f64,
    /// Slope distance, metres; `None` for no return.
    pub distance: Option<f64>,
    /// 0..1.
    pub intensity: f32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub setup: u16,
    pub seq: u32,
    pub timestamp_us: u64,
    pub points: Vec<FramePoint>,
}

fn angle_units(a: f64) -> u32 {
    (a.rem_euclid(std::f64::consts::TAU) / ANGLE_UNIT).round() as u64 as u32
}

impl FramePoint {
    /// The point as its fixed-point encoding reads back (what a receiver sees).
    pub fn quantised(&self) -> FramePoint {
        let mut b = [0u8; POINT];
        self.write(&mut b);
        FramePoint::read(&b)
    }

    fn write(&self, b: &mut [u8]) {
        b[0..4].copy_from_slice(&angle_units(self.hz).to_le_bytes());
        b[4..8].copy_from_slice(&angle_units(self.v).to_le_bytes());
        let (dist, flags) = match self.distance {
            Some(d) => (
                ((d / DISTANCE_UNIT).round().clamp(0.0, f64::from(u32::MAX))) as u32,
                0,
            ),
            None => (0, NO_RETURN),
        };
        b[8..12].copy_from_slice(&dist.to_le_bytes());
        let i = (f64::from(self.intensity).clamp(0.0, 1.0) * 65535.0).round() as u16;
        b[12..14].copy_from_slice(&i.to_le_bytes());
        b[14] = flags;
        b[15] = 0;
    }

    fn read(b: &[u8]) -> FramePoint {
        let u32_at = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
        let no_return = b[14] & NO_RETURN != 0;
        FramePoint {
            hz: f64::from(u32_at(0)) * ANGLE_UNIT,
            v: f64::from(u32_at(4)) * ANGLE_UNIT,
            distance: (!no_return).then(|| f64::from(u32_at(8)) * DISTANCE_UNIT),
            intensity: f32::from(u16::from_le_bytes([b[12], b[13]])) / 65535.0,
        }
    }
}

/// Why a frame candidate was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// Not enough bytes yet.
    Incomplete,
    BadHeader,
    BadChecksum,
}

impl Frame {
    /// Appends the encoded frame to `out`. Frames hold 1..=4096 points.
    pub fn encode(&self, out: &mut Vec<u8>) {
        debug_assert!((1..=MAX_POINTS).contains(&self.points.len()));
        let start = out.len();
        out.extend_from_slice(&SYNC);
        out.push(VERSION);
        out.push(0);
        out.extend_from_slice(&self.setup.to_le_bytes());
        out.extend_from_slice(&[0, 0]);
        out.extend_from_slice(&self.seq.to_le_bytes());
        out.extend_from_slice(&self.timestamp_us.to_le_bytes());
        out.extend_from_slice(&(self.points.len() as u16).to_le_bytes());
        // The header has its own check, so a corrupt count is refused
        // before the receiver waits for a body that is not coming.
        let header_crc = super::geocom::crc16(&out[start..start + 22]);
        out.extend_from_slice(&header_crc.to_le_bytes());
        for p in &self.points {
            let at = out.len();
            out.resize(at + POINT, 0);
            p.write(&mut out[at..]);
        }
        let crc = crc32c::crc32c(&out[start..]);
        out.extend_from_slice(&crc.to_le_bytes());
    }

    /// Decodes a frame at the start of `b` (which begins with `SYNC`):
    /// the frame and its length in bytes.
    pub fn decode(b: &[u8]) -> Result<(Frame, usize), Reject> {
        if b.len() < HEADER {
            return Err(Reject::Incomplete);
        }
        let count = usize::from(u16::from_le_bytes([b[20], b[21]]));
        let header_crc = u16::from_le_bytes([b[22], b[23]]);
        if b[0..2] != SYNC
            || b[2] != VERSION
            || !(1..=MAX_POINTS).contains(&count)
            || super::geocom::crc16(&b[..22]) != header_crc
        {
            return Err(Reject::BadHeader);
        }
        let len = HEADER + POINT * count + 4;
        if b.len() < len {
            return Err(Reject::Incomplete);
        }
        let body = &b[..len - 4];
        let crc = u32::from_le_bytes([b[len - 4], b[len - 3], b[len - 2], b[len - 1]]);
        if crc32c::crc32c(body) != crc {
            return Err(Reject::BadChecksum);
        }
        let points = body[HEADER..]
            .chunks_exact(POINT)
            .map(FramePoint::read)
            .collect();
        let frame = Frame {
            setup: u16::from_le_bytes([b[4], b[5]]),
            seq: u32::from_le_bytes([b[8], b[9], b[10], b[11]]),
            timestamp_us: u64::from_le_bytes([
                b[12], b[13], b[14], b[15], b[16], b[17], b[18], b[19],
            ]),
            points,
        };
        Ok((frame, len))
    }
}
