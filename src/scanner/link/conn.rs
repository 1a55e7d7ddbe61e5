//! One connection's transport: open the TCP socket or serial line, send
//! a GeoCOM request and wait for its reply, and meanwhile deliver the
//! point frames that arrive, each exactly once.

use std::sync::atomic::Ordering;
use std::time::Duration;

use bytes::BytesMut;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::net::TcpStream;

use super::{Control, Drop, KEEPALIVE, LinkError, LinkState, Reply, Session, Until};
use crate::cloud::{Batch, Point};
use crate::scanner::codec::{Decoder, DecoderStats, Message};
use crate::scanner::frame::Frame;
use crate::scanner::geocom::Line;
use crate::scanner::rpc;

/// A TCP connection or a serial line.
pub(super) trait Stream: AsyncRead + AsyncWrite + Unpin + Send {}
impl<T: AsyncRead + AsyncWrite + Unpin + Send> Stream for T {}

/// The device path and baud rate of a `serial://` address.
pub(super) fn serial_address(address: &str) -> Option<(String, u32)> {
    let rest = address.strip_prefix("serial://")?;
    let (path, query) = rest.split_once('?').unwrap_or((rest, ""));
    let baud = query
        .split('&')
        .find_map(|kv| kv.strip_prefix("baud="))
        .and_then(|b| b.parse().ok())
        .unwrap_or(115_200);
    Some((path.to_string(), baud))
}

pub(super) struct Conn {
    stream: Box<dyn Stream>,
    buf: BytesMut,
    decoder: Decoder,
    trid: u16,
    stats_seen: DecoderStats,
}

impl Session {
    pub(super) async fn connect(&self) -> Result<Conn, Drop> {
        let stream: Box<dyn Stream> = match serial_address(&self.config.address) {
            Some((path, baud)) => {
                use tokio_serial::SerialPortBuilderExt;
                let port = tokio_serial::new(&path, baud)
                    .open_native_async()
                    .map_err(|e| Drop::Io(format!("{path}: {e}")))?;
                Box::new(port)
            }
            None => {
                let address = self
                    .config
                    .address
                    .strip_prefix("tcp://")
                    .unwrap_or(&self.config.address);
                let stream =
                    tokio::time::timeout(self.config.reply_timeout, TcpStream::connect(address))
                        .await
                        .map_err(|_| Drop::Io("connect timed out".into()))??;
                let _ = stream.set_nodelay(true);
                Box::new(stream)
            }
        };
        Ok(Conn {
            stream,
            buf: BytesMut::with_capacity(1 << 16),
            decoder: Decoder::new(),
            trid: 0,
            stats_seen: Default::default(),
        })
    }

    /// Delivers a frame unless it was delivered before.
    pub(super) async fn frame(&mut self, f: Frame) -> Result<(), Drop> {
        self.counters.frames.fetch_add(1, Ordering::Relaxed);
        let Some(scan) = self.scan.as_mut() else {
            return Ok(());
        };
        let seq = f.seq as usize;
        if f.setup != scan.setup.id as u16 || seq >= scan.delivered.len() {
            return Ok(());
        }
        if scan.delivered[seq] {
            self.counters.duplicates.fetch_add(1, Ordering::Relaxed);
            return Ok(());
        }
        if seq > 0 && !scan.delivered[seq - 1] {
            self.counters.gaps.fetch_add(1, Ordering::Relaxed);
        }
        scan.delivered[seq] = true;
        scan.done += 1;
        self.counters
            .setup_frames_done
            .store(scan.done as u64, Ordering::Relaxed);
        let points: Vec<Point> = f
            .points
            .iter()
            .filter_map(|p| {
                let [x, y, z] = scan.station.point(p)?;
                Some(Point {
                    x,
                    y,
                    z,
                    intensity: Some(p.intensity),
                    rgb: None,
                })
            })
            .collect();
        self.counters
            .points
            .fetch_add(points.len() as u64, Ordering::Relaxed);
        let batch = Batch {
            setup: scan.setup.clone(),
            points,
        };
        self.tx
            .send(batch)
            .await
            .map_err(|_| Drop::Fatal(LinkError::Closed))
    }

    pub(super) fn stop_wanted(&self) -> bool {
        *self.control.borrow() == Control::Stop
    }

    /// Reads what has arrived (waiting up to `wait`), handling frames;
    /// returns a reply line if one came, or `None` once the wait is over
    /// or what `until` names has happened.
    pub(super) async fn pump(
        &mut self,
        conn: &mut Conn,
        wait: Duration,
        until: Until,
    ) -> Result<Option<Line>, Drop> {
        loop {
            while let Some(msg) = conn.decoder.next(&mut conn.buf) {
                match msg {
                    Message::Frame(f) => self.frame(f).await?,
                    Message::Line(line @ Line::Reply { .. }) => return Ok(Some(line)),
                    Message::Line(_) => {}
                }
            }
            if let Until::Frames { all_in } = until {
                // The last frame in: ask for the status now, not after `idle`.
                let complete = self
                    .scan
                    .as_ref()
                    .is_some_and(|s| s.done >= s.delivered.len());
                if (all_in && complete) || (self.stop_wanted() && !self.stop_sent) {
                    return Ok(None);
                }
            }
            let s = conn.decoder.stats();
            self.counters
                .crc_errors
                .fetch_add(s.crc_errors - conn.stats_seen.crc_errors, Ordering::Relaxed);
            self.counters
                .skipped_bytes
                .fetch_add(s.skipped - conn.stats_seen.skipped, Ordering::Relaxed);
            conn.stats_seen = s;
            match tokio::time::timeout(wait, conn.stream.read_buf(&mut conn.buf)).await {
                Err(_) => return Ok(None),
                Ok(Ok(0)) => return Err(Drop::Io("connection closed by the scanner".into())),
                Ok(Ok(n)) => {
                    self.counters.bytes.fetch_add(n as u64, Ordering::Relaxed);
                }
                Ok(Err(e)) => return Err(e.into()),
            }
        }
    }

    pub(super) async fn request(
        &mut self,
        conn: &mut Conn,
        rpc_no: u32,
        params: Vec<String>,
    ) -> Result<Reply, Drop> {
        conn.trid = (conn.trid + 1) % 32768;
        let trid = conn.trid;
        let line = Line::Request {
            rpc: rpc_no,
            trid: Some(trid),
            crc: None,
            params,
        };
        conn.stream
            .write_all(format!("\n{}", line.encode(true)).as_bytes())
            .await?;
        let deadline = tokio::time::Instant::now() + self.config.reply_timeout;
        loop {
            let left = deadline.saturating_duration_since(tokio::time::Instant::now());
            if left.is_zero() {
                return Err(Drop::Io(format!("no reply to RPC {rpc_no}")));
            }
            if let Some(Line::Reply {
                rc_com,
                trid: t,
                rc,
                values,
                crc,
            }) = self.pump(conn, left, Until::Reply).await?
            {
                if t != trid || crc == Some(false) {
                    continue;
                }
                if rc_com != 0 {
                    return Ok(Err(rc_com));
                }
                return Ok(if rc == rpc::GRC_OK {
                    Ok(values)
                } else {
                    Err(rc)
                });
            }
        }
    }

    pub(super) async fn status(&mut self, conn: &mut Conn) -> Result<Vec<f64>, Drop> {
        match self.request(conn, rpc::FEN_GET_SCAN_STATUS, vec![]).await? {
            Ok(v) => Ok(v.iter().map(|x| x.parse().unwrap_or(f64::NAN)).collect()),
            Err(rc) => Err(Drop::Io(format!("scan status refused ({rc})"))),
        }
    }
    /// Waits while the crew wants the scanner stopped, asking it for a
    /// null reply now and then so a dead link is still noticed.
    pub(super) async fn hold(&mut self, conn: &mut Conn) -> Result<(), Drop> {
        let mut control = self.control.clone();
        while self.stop_wanted() {
            self.counters.set_state(LinkState::Stopped);
            tokio::select! {
                changed = control.changed() => {
                    if changed.is_err() {
                        // Nobody can say `Start` any more: hold for good.
                        tokio::time::sleep(KEEPALIVE).await;
                    }
                }
                _ = tokio::time::sleep(KEEPALIVE) => {
                    if let Err(rc) = self.request(conn, rpc::COM_NULL_PROC, vec![]).await? {
                        return Err(Drop::Io(format!("NullProc refused ({rc})")));
                    }
                }
            }
        }
        self.counters.set_state(LinkState::Scanning);
        Ok(())
    }
}
