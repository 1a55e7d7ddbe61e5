//! A pseudo-terminal pair for the fake scanner's serial side, as gpsd's
//! gpsfake does: the fake serves the master, clients open the slave's path
//! like any serial device.

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::OwnedFd;
use std::path::PathBuf;
use std::pin::Pin;
use std::task::{Context, Poll, ready};

use nix::fcntl::{FcntlArg, OFlag, fcntl};
use nix::pty::openpty;
use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};
use tokio::io::unix::AsyncFd;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};

/// The master side, as an async byte stream.
pub struct PtyMaster {
    inner: AsyncFd<File>,
    /// Held open so the master never sees the line hang up between clients.
    _slave: OwnedFd,
}

/// Opens a raw (no echo, no line editing) pty pair: the master, and the
/// path of the slave for clients.
pub fn open() -> std::io::Result<(PtyMaster, PathBuf)> {
    let pair = openpty(None, None).map_err(std::io::Error::from)?;
    let mut raw = tcgetattr(&pair.slave).map_err(std::io::Error::from)?;
    cfmakeraw(&mut raw);
    tcsetattr(&pair.slave, SetArg::TCSANOW, &raw).map_err(std::io::Error::from)?;
    let path = nix::unistd::ttyname(&pair.slave).map_err(std::io::Error::from)?;
    let flags = OFlag::from_bits_truncate(
        fcntl(&pair.master, FcntlArg::F_GETFL).map_err(std::io::Error::from)?,
    );
    fcntl(&pair.master, FcntlArg::F_SETFL(flags | OFlag::O_NONBLOCK))
        .map_err(std::io::Error::from)?;
    // SAFETY: the AsyncFd owns the File, which owns the descriptor: it
    // stays open and the same for the AsyncFd's whole life.
    let inner =
        unsafe { AsyncFd::register(File::from(pair.master)) }.map_err(|e| e.into_parts().1)?;
    Ok((
        PtyMaster {
            inner,
            _slave: pair.slave,
        },
        path,
    ))
}

impl AsyncRead for PtyMaster {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<std::io::Result<()>> {
        loop {
            let mut guard = ready!(self.inner.poll_read_ready(cx))?;
            let unfilled = buf.initialize_unfilled();
            match guard.try_io(|f| f.get_ref().read(unfilled)) {
                Ok(Ok(n)) => {
                    buf.advance(n);
                    return Poll::Ready(Ok(()));
                }
                Ok(Err(e)) => return Poll::Ready(Err(e)),
                Err(_would_block) => continue,
            }
        }
    }
}

impl AsyncWrite for PtyMaster {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        data: &[u8],
    ) -> Poll<std::io::Result<usize>> {
        loop {
            let mut guard = ready!(self.inner.poll_write_ready(cx))?;
            match guard.try_io(|f| f.get_ref().write(data)) {
                Ok(result) => return Poll::Ready(result),
                Err(_would_block) => continue,
            }
        }
    }

    fn poll_flush(self: Pin<&mut Self>, _cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Poll::Ready(Ok(()))
    }

    fn poll_shutdown(self: Pin<&mut Self>, _cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Poll::Ready(Ok(()))
    }
}
