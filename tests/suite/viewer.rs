//! Streaming to a tev viewer (`--display`): a test server on loopback, decoding tev's packets
//! from the protocol's description, receives the create packet and updates whose pixels are
//! the film's when they were sent; a viewer that closes or is not there costs one warning,
//! and the render's output is the same as without a viewer.

use std::io::Read;
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::thread::JoinHandle;
use std::time::Duration;

use bounce::output::{read_film_exr, Image};
use bounce::viewer::{Viewer, CREATE_IMAGE, UPDATE_IMAGE_V3};

use crate::common;

/// One packet as tev reads it.
#[derive(Debug)]
enum Packet {
    Create {
        name: String,
        width: i32,
        height: i32,
        channels: Vec<String>,
    },
    Update {
        name: String,
        /// (x, y, width, height).
        rect: (i32, i32, i32, i32),
        /// Per channel, its values in row order.
        values: Vec<Vec<f32>>,
    },
}

/// Reads the fields of one packet's body, in order.
struct Fields<'a>(&'a [u8]);

impl Fields<'_> {
    fn take(&mut self, n: usize) -> &[u8] {
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        head
    }
    fn u8(&mut self) -> u8 {
        self.take(1)[0]
    }
    fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.take(8).try_into().unwrap())
    }
    fn string(&mut self) -> String {
        let end = self.0.iter().position(|b| *b == 0).expect("NUL-terminated");
        let s = String::from_utf8(self.take(end).to_vec()).unwrap();
        self.take(1);
        s
    }
}

fn decode(body: &[u8]) -> Packet {
    let mut f = Fields(body);
    let kind = f.u8();
    let _grab_focus = f.u8();
    let name = f.string();
    match kind {
        CREATE_IMAGE => {
            let (width, height, n) = (f.i32(), f.i32(), f.i32());
            let channels = (0..n).map(|_| f.string()).collect();
            assert!(f.0.is_empty(), "create packet has trailing bytes");
            Packet::Create {
                name,
                width,
                height,
                channels,
            }
        }
        UPDATE_IMAGE_V3 => {
            let n = f.i32() as usize;
            let _channels: Vec<String> = (0..n).map(|_| f.string()).collect();
            let rect = (f.i32(), f.i32(), f.i32(), f.i32());
            let offsets: Vec<i64> = (0..n).map(|_| f.i64()).collect();
            let strides: Vec<i64> = (0..n).map(|_| f.i64()).collect();
            let data: Vec<f32> =
                f.0.chunks_exact(4)
                    .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                    .collect();
            let pixels = (rect.2 * rect.3) as usize;
            let values = (0..n)
                .map(|c| {
                    (0..pixels)
                        .map(|p| data[(offsets[c] + p as i64 * strides[c]) as usize])
                        .collect()
                })
                .collect();
            Packet::Update { name, rect, values }
        }
        other => panic!("unexpected packet type {other}"),
    }
}

/// Reads packets from `socket` until it closes; with `close_after`, closes after that many.
fn receive(mut socket: TcpStream, close_after: Option<usize>) -> Vec<Packet> {
    let mut packets = Vec::new();
    loop {
        if close_after == Some(packets.len()) {
            return packets;
        }
        let mut length = [0u8; 4];
        if socket.read_exact(&mut length).is_err() {
            return packets;
        }
        let length = u32::from_le_bytes(length) as usize;
        let mut body = vec![0u8; length - 4];
        socket.read_exact(&mut body).expect("a whole packet");
        packets.push(decode(&body));
    }
}

/// A tev stand-in on a free loopback port: accepts one client and collects its packets.
fn tev_server(close_after: Option<usize>) -> (String, JoinHandle<Vec<Packet>>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let address = listener.local_addr().unwrap().to_string();
    let server = std::thread::spawn(move || {
        let (socket, _) = listener.accept().unwrap();
        receive(socket, close_after)
    });
    (address, server)
}

/// The frames the updates carry: each a whole image of `size`, as interleaved RGB, put
/// together from its strips.
fn frames(packets: &[Packet], size: (i32, i32)) -> Vec<Vec<[f32; 3]>> {
    let mut frames = Vec::new();
    let mut current: Vec<[f32; 3]> = Vec::new();
    for packet in packets {
        let Packet::Update { rect, values, .. } = packet else {
            continue;
        };
        let (x, y, w, h) = *rect;
        assert_eq!((x, w), (0, size.0), "strips are whole rows");
        assert_eq!(
            y as usize,
            current.len() / size.0 as usize,
            "strips in order"
        );
        current.extend((0..(w * h) as usize).map(|p| [values[0][p], values[1][p], values[2][p]]));
        if y + h == size.1 {
            frames.push(std::mem::take(&mut current));
        }
    }
    assert!(current.is_empty(), "a frame was cut off");
    frames
}

fn rgb(image: &Image) -> Vec<[f32; 3]> {
    image.pixels.iter().map(|p| [p[0], p[1], p[2]]).collect()
}

fn image(width: u32, height: u32, f: impl Fn(usize) -> f32) -> Image {
    Image {
        width,
        height,
        pixels: (0..(width * height) as usize)
            .map(|i| [f(i), f(i) * 0.5, -f(i), 1.0])
            .collect(),
    }
}

#[test]
fn the_viewer_gets_the_image_created_then_each_frame_sent_whole() {
    let (address, server) = tev_server(None);
    // Tall enough for several strips.
    let (width, height) = (300u32, 400u32);
    let first = image(width, height, |i| i as f32);
    let second = image(width, height, |i| 1e6 - i as f32);
    let viewer = Viewer::connect(&address, "frames.exr", (width, height));
    viewer.show(&first);
    std::thread::sleep(Duration::from_millis(200));
    viewer.show(&second);
    assert_eq!(viewer.finish(Duration::from_secs(10)), None);
    let packets = server.join().unwrap();

    let Packet::Create {
        name,
        width: w,
        height: h,
        channels,
    } = &packets[0]
    else {
        panic!("the first packet creates the image: {:?}", packets[0]);
    };
    assert_eq!((name.as_str(), *w, *h), ("frames.exr", 300, 400));
    assert_eq!(channels, &["R", "G", "B"]);
    assert!(packets[1..]
        .iter()
        .all(|p| matches!(p, Packet::Update { name, .. } if name == "frames.exr")));
    assert!(packets.len() > 2, "a 300x400 frame goes in several strips");
    let frames = frames(&packets, (300, 400));
    // A frame still unsent when a newer one comes is replaced, so the first may be skipped;
    // every frame sent is one shown, whole, and the last is the last shown.
    assert!(!frames.is_empty() && frames.len() <= 2);
    assert_eq!(frames.last().unwrap(), &rgb(&second));
    if frames.len() == 2 {
        assert_eq!(frames[0], rgb(&first));
    }
}

fn render_exr(out: &Path, extra: &[&str]) -> std::process::Output {
    let scene = common::scene_path("cornell-box.gltf");
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "48",
        "--height",
        "32",
        // Enough passes that, even on a fast device, many frames go out along the way.
        "--spp",
        "256",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    common::bounce(&args)
}

/// [`render_exr`] streaming to `address`, one sample per submission and the film shown to
/// the viewer after each, so it is read back and sent many times along the way.
fn streamed(out: &Path, address: &str) -> std::process::Output {
    render_exr(
        out,
        &[
            "--display",
            address,
            "--display-every",
            "0.001ms",
            "--max-submission",
            "1ms",
        ],
    )
}

fn beauty(path: &Path) -> Vec<[f32; 3]> {
    let (_, _, layers, _) = read_film_exr(path).unwrap();
    let main = layers.iter().find(|l| l.name.is_empty()).unwrap();
    let [r, g, b] = ["R", "G", "B"].map(|c| main.channel(c).unwrap());
    (0..r.len()).map(|i| [r[i], g[i], b[i]]).collect()
}

#[test]
fn a_render_streams_its_film_and_ends_with_the_image_it_writes() {
    let dir = common::temp_dir("viewer-render");
    let out = dir.join("streamed.exr");
    let (address, server) = tev_server(None);
    let o = streamed(&out, &address);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(
        !common::stderr(&o).contains("warning"),
        "{}",
        common::stderr(&o)
    );
    let packets = server.join().unwrap();
    assert!(
        matches!(&packets[0], Packet::Create { name, width: 48, height: 32, .. } if name == "streamed.exr"),
        "{:?}",
        packets[0]
    );
    let frames = frames(&packets, (48, 32));
    let last = beauty(&out);
    assert_eq!(
        frames.last(),
        Some(&last),
        "the last frame is the image written"
    );
    // Frames along the way are earlier films: not yet the final image.
    assert!(frames.len() >= 2, "{} frames", frames.len());
    assert_ne!(frames[0], last);
}

#[test]
fn a_viewer_that_goes_away_costs_one_warning_and_nothing_else() {
    let dir = common::temp_dir("viewer-gone");
    let plain = dir.join("plain.exr");
    let o = render_exr(&plain, &[]);
    assert!(o.status.success(), "{}", common::stderr(&o));

    // A viewer that takes the create packet and closes.
    let closed = dir.join("closed.exr");
    let (address, server) = tev_server(Some(1));
    let o = streamed(&closed, &address);
    let stderr = common::stderr(&o);
    assert!(o.status.success(), "{stderr}");
    assert!(matches!(server.join().unwrap()[0], Packet::Create { .. }));
    assert_eq!(stderr.matches("warning").count(), 1, "{stderr}");
    assert!(
        stderr.contains(&format!("the viewer at {address}")),
        "{stderr}"
    );
    assert_eq!(beauty(&closed), beauty(&plain));

    // Nothing listening at all.
    let free = TcpListener::bind("127.0.0.1:0").unwrap();
    let address = free.local_addr().unwrap().to_string();
    drop(free);
    let absent = dir.join("absent.exr");
    let o = render_exr(&absent, &["--display", &address]);
    let stderr = common::stderr(&o);
    assert!(o.status.success(), "{stderr}");
    assert_eq!(stderr.matches("warning").count(), 1, "{stderr}");
    assert!(stderr.contains("cannot be reached"), "{stderr}");
    assert_eq!(beauty(&absent), beauty(&plain));
}
