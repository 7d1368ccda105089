//! Streaming the film to a running tev viewer (`--display HOST:PORT`), from a background
//! thread that rendering never waits on.
//!
//! The render hands over a frame whenever it has read the film back; a frame not yet sent is
//! replaced by the newer one, so a slow viewer or network sees fewer frames, never an older
//! one, and never slows the render. The thread connects, creates the image, and sends each
//! frame as row strips of at most [`STRIP_BYTES`]. Any failure (nothing listening, the
//! viewer closed, a write that times out) ends the stream: it is reported once, through
//! [`Viewer::take_warning`], and the render goes on.

mod tev_packets;

use std::io::Write as _;
use std::net::{TcpStream, ToSocketAddrs};
use std::sync::mpsc;
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use crate::output::Image;
pub use tev_packets::{CREATE_IMAGE, UPDATE_IMAGE_V3};

/// The channels sent: the beauty's colour.
pub const CHANNELS: [&str; 3] = ["R", "G", "B"];

/// Largest update packet's pixel data; larger frames go as several strips of rows.
pub const STRIP_BYTES: usize = 1 << 20;

/// How long connecting, and each write, may take before the viewer counts as gone.
const NETWORK_TIMEOUT: Duration = Duration::from_secs(5);

/// What the render and the sending thread share.
#[derive(Default)]
struct Shared {
    slot: Mutex<Slot>,
    wake: Condvar,
}

#[derive(Default)]
struct Slot {
    /// The newest frame not yet taken by the thread: interleaved RGB.
    frame: Option<Vec<f32>>,
    /// No more frames will come.
    closing: bool,
    /// The stream has ended; frames are dropped.
    gone: bool,
    /// Why it ended, until the render has reported it.
    warning: Option<String>,
}

/// A connection to a viewer, made and fed by its own thread.
pub struct Viewer {
    shared: Arc<Shared>,
    /// Disconnects when the thread ends.
    ended: mpsc::Receiver<()>,
    size: (u32, u32),
}

impl Viewer {
    /// Starts streaming a `width`×`height` image called `name` to the tev at `address`
    /// (HOST:PORT). Returns at once; connecting happens on the thread.
    pub fn connect(address: &str, name: &str, (width, height): (u32, u32)) -> Viewer {
        let shared = Arc::new(Shared::default());
        let (ended_tx, ended) = mpsc::channel::<()>();
        let (thread_shared, address, name) =
            (Arc::clone(&shared), address.to_owned(), name.to_owned());
        std::thread::spawn(move || {
            let _ended = ended_tx;
            let result = stream(&thread_shared, &address, &name, (width, height));
            let mut slot = thread_shared.slot.lock().unwrap_or_else(|e| e.into_inner());
            slot.gone = true;
            slot.frame = None;
            if let Err(cause) = result {
                slot.warning = Some(format!(
                    "the viewer at {address} {cause}; rendering goes on without it"
                ));
            }
        });
        Viewer {
            shared,
            ended,
            size: (width, height),
        }
    }

    /// Hands `image` to the thread, replacing a frame it has not sent yet. Never blocks on
    /// the network.
    pub fn show(&self, image: &Image) {
        assert_eq!((image.width, image.height), self.size, "frame size");
        let mut slot = self.shared.slot.lock().unwrap_or_else(|e| e.into_inner());
        if slot.gone {
            return;
        }
        slot.frame = Some(
            image
                .pixels
                .iter()
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect(),
        );
        self.shared.wake.notify_one();
    }

    /// Whether the stream has ended (frames shown now are dropped).
    pub fn is_gone(&self) -> bool {
        self.shared
            .slot
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .gone
    }

    /// Why the stream ended, the first time it is asked after it did.
    pub fn take_warning(&self) -> Option<String> {
        let mut slot = self.shared.slot.lock().unwrap_or_else(|e| e.into_inner());
        slot.warning.take()
    }

    /// Tells the thread that no frame comes after those shown, and waits up to `wait` for
    /// it to finish sending them; returns a warning not yet taken, or one saying the viewer
    /// was too slow.
    pub fn finish(self, wait: Duration) -> Option<String> {
        self.close();
        if let Err(mpsc::RecvTimeoutError::Timeout) = self.ended.recv_timeout(wait) {
            return Some(format!(
                "the viewer did not take the final image within {} s",
                wait.as_secs()
            ));
        }
        self.take_warning()
    }

    fn close(&self) {
        let mut slot = self.shared.slot.lock().unwrap_or_else(|e| e.into_inner());
        slot.closing = true;
        self.shared.wake.notify_one();
    }
}

impl Drop for Viewer {
    /// A viewer dropped without [`Viewer::finish`] (the render failed) lets its thread end
    /// once the frames shown are sent.
    fn drop(&mut self) {
        self.close();
    }
}

/// The thread's work: connect, create the image, send frames until closing. The error says
/// what went wrong, after "the viewer at HOST:PORT".
fn stream(shared: &Shared, address: &str, name: &str, size: (u32, u32)) -> Result<(), String> {
    let mut socket = connect(address)?;
    let send = |socket: &mut TcpStream, bytes: &[u8]| {
        socket
            .write_all(bytes)
            .map_err(|e| format!("stopped taking updates ({e})"))
    };
    send(
        &mut socket,
        &tev_packets::create_image(name, size.0, size.1, &CHANNELS),
    )?;
    loop {
        let frame = {
            let mut slot = shared.slot.lock().unwrap_or_else(|e| e.into_inner());
            while slot.frame.is_none() && !slot.closing {
                slot = shared.wake.wait(slot).unwrap_or_else(|e| e.into_inner());
            }
            match slot.frame.take() {
                Some(frame) => frame,
                None => break,
            }
        };
        for packet in strips(name, size, &frame) {
            send(&mut socket, &packet)?;
        }
    }
    let _ = socket.shutdown(std::net::Shutdown::Write);
    Ok(())
}

fn connect(address: &str) -> Result<TcpStream, String> {
    let addresses = address
        .to_socket_addrs()
        .map_err(|e| format!("cannot be found ({e})"))?;
    let mut last = String::from("has no address");
    for candidate in addresses {
        match TcpStream::connect_timeout(&candidate, NETWORK_TIMEOUT) {
            Ok(socket) => {
                socket
                    .set_write_timeout(Some(NETWORK_TIMEOUT))
                    .and_then(|()| socket.set_nodelay(true))
                    .map_err(|e| format!("cannot be used ({e})"))?;
                return Ok(socket);
            }
            Err(e) => last = format!("cannot be reached ({e})"),
        }
    }
    Err(last)
}

/// The update packets of one interleaved-RGB frame, in strips of whole rows.
fn strips<'a>(
    name: &'a str,
    (width, height): (u32, u32),
    frame: &'a [f32],
) -> impl Iterator<Item = Vec<u8>> + 'a {
    let row_values = width as usize * CHANNELS.len();
    let rows = (STRIP_BYTES / (row_values * 4).max(1)).max(1) as u32;
    (0..height).step_by(rows as usize).map(move |y| {
        let h = rows.min(height - y);
        let start = y as usize * row_values;
        let values = &frame[start..start + h as usize * row_values];
        tev_packets::update_image(name, &CHANNELS, (0, y), (width, h), values)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_large_frame_goes_in_strips_of_whole_rows_covering_it_once() {
        let (width, height) = (1000u32, 300u32);
        let frame: Vec<f32> = (0..width * height * 3).map(|i| i as f32).collect();
        let packets: Vec<Vec<u8>> = strips("x", (width, height), &frame).collect();
        // 1 MiB holds 87 rows of 12,000 bytes: 4 strips.
        assert_eq!(packets.len(), 4);
        let mut next_row = 0;
        for packet in &packets {
            assert!(packet.len() <= STRIP_BYTES + 256);
            // After length, type, focus, "x\0", channel count and names: x, y, width, height.
            let field = |at: usize| i32::from_le_bytes(packet[at..at + 4].try_into().unwrap());
            let at = 4 + 1 + 1 + 2 + 4 + 6;
            assert_eq!(
                (field(at), field(at + 4), field(at + 8)),
                (0, next_row, 1000)
            );
            next_row += field(at + 12);
        }
        assert_eq!(next_row, 300);
    }
}
