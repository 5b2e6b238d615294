//! End-to-end tests of `wlppm report DIR` through the binary: figures are drawn from the files of
//! a results directory (a `run` directory with part folders and replicate bands, and a `simulate`
//! directory with one realization), are valid non-trivial PNG and SVG files, are all referenced
//! by report.md, and are byte-identical when the report is drawn again.
//!
//! Oracles: the PNG container format (signature, chunk CRC-32 per ISO/IEC 15948, IHDR, IEND),
//! SVG structure, the case colours the report documents, and — to show the figures come from
//! the files rather than from a run's memory — reports drawn after editing, truncating or
//! deleting a table.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use wlppm::store::{self, CurveRow, RealizationRow, TableMeta};

fn wlppm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wlppm"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("run wlppm")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) {
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(o));
}

fn run_smoke(dir: &Path) {
    ok(&wlppm(&["run", "studies/smoke.toml", "--out", dir.to_str().unwrap(), "--no-report", "--quiet"]));
    assert!(!dir.join("report.md").exists(), "--no-report must not draw");
    assert!(!dir.join("figures").exists(), "--no-report must not draw");
}

fn report(dir: &Path) -> Output {
    wlppm(&["report", dir.to_str().unwrap()])
}

/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), as PNG chunks use it.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// Checks the PNG container and returns (width, height, IDAT bytes).
fn check_png(path: &Path) -> (u32, u32, usize) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}: PNG signature", path.display());
    let mut i = 8;
    let mut chunks = Vec::new();
    let (mut w, mut h, mut idat) = (0, 0, 0usize);
    while i + 12 <= b.len() {
        let len = u32::from_be_bytes(b[i..i + 4].try_into().unwrap()) as usize;
        let kind = std::str::from_utf8(&b[i + 4..i + 8]).unwrap().to_owned();
        assert!(i + 12 + len <= b.len(), "{}: chunk {kind} runs past the end", path.display());
        let crc = u32::from_be_bytes(b[i + 8 + len..i + 12 + len].try_into().unwrap());
        assert_eq!(crc, crc32(&b[i + 4..i + 8 + len]), "{}: CRC of chunk {kind}", path.display());
        if kind == "IHDR" {
            w = u32::from_be_bytes(b[i + 8..i + 12].try_into().unwrap());
            h = u32::from_be_bytes(b[i + 12..i + 16].try_into().unwrap());
            assert_eq!(b[i + 16], 8, "bit depth 8");
            assert!(b[i + 17] == 2 || b[i + 17] == 6, "RGB or RGBA colour type");
        }
        if kind == "IDAT" {
            idat += len;
        }
        chunks.push(kind);
        i += 12 + len;
    }
    assert_eq!(i, b.len(), "{}: trailing bytes after the last chunk", path.display());
    assert_eq!(chunks.first().map(String::as_str), Some("IHDR"), "{}", path.display());
    assert_eq!(chunks.last().map(String::as_str), Some("IEND"), "{}", path.display());
    (w, h, idat)
}

// ---------------------------------------------------------------------------------------------
// A small PNG decoder (zlib inflate per RFC 1950/1951, after Mark Adler's puff.c; PNG filters per
// the PNG specification §9) so the test can look at the pixels without an image crate.
// ---------------------------------------------------------------------------------------------

struct Bits<'a> {
    data: &'a [u8],
    pos: usize,
    buf: u32,
    cnt: u32,
}

impl Bits<'_> {
    fn get(&mut self, need: u32) -> u32 {
        while self.cnt < need {
            let byte = *self.data.get(self.pos).expect("inflate: input ends early");
            self.buf |= u32::from(byte) << self.cnt;
            self.pos += 1;
            self.cnt += 8;
        }
        let v = self.buf & ((1u32 << need) - 1);
        self.buf = if need == 32 { 0 } else { self.buf >> need };
        self.cnt -= need;
        v
    }
}

struct Huffman {
    count: [u16; 16],
    symbol: Vec<u16>,
}

fn huffman(lengths: &[u8]) -> Huffman {
    let mut count = [0u16; 16];
    for &l in lengths {
        count[l as usize] += 1;
    }
    let mut offs = [0u16; 16];
    for len in 1..15 {
        offs[len + 1] = offs[len] + count[len];
    }
    let mut symbol = vec![0u16; lengths.len()];
    for (sym, &l) in lengths.iter().enumerate() {
        if l != 0 {
            symbol[offs[l as usize] as usize] = sym as u16;
            offs[l as usize] += 1;
        }
    }
    Huffman { count, symbol }
}

fn decode(b: &mut Bits, h: &Huffman) -> u16 {
    let (mut code, mut first, mut index) = (0i32, 0i32, 0i32);
    for len in 1..16 {
        code |= b.get(1) as i32;
        let count = i32::from(h.count[len]);
        if code - count < first {
            return h.symbol[(index + (code - first)) as usize];
        }
        index += count;
        first += count;
        first <<= 1;
        code <<= 1;
    }
    panic!("inflate: bad Huffman code");
}

const LEN_BASE: [u16; 29] =
    [3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258];
const LEN_EXTRA: [u8; 29] = [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0];
const DIST_BASE: [u16; 30] = [
    1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257, 385, 513, 769, 1025, 1537, 2049, 3073, 4097, 6145,
    8193, 12289, 16385, 24577,
];
const DIST_EXTRA: [u8; 30] =
    [0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13];

fn inflate_codes(b: &mut Bits, out: &mut Vec<u8>, lit: &Huffman, dist: &Huffman) {
    loop {
        let sym = decode(b, lit) as usize;
        if sym < 256 {
            out.push(sym as u8);
        } else if sym == 256 {
            return;
        } else {
            let s = sym - 257;
            assert!(s < 29, "inflate: bad length symbol");
            let len = LEN_BASE[s] as usize + b.get(u32::from(LEN_EXTRA[s])) as usize;
            let d = decode(b, dist) as usize;
            assert!(d < 30, "inflate: bad distance symbol");
            let back = DIST_BASE[d] as usize + b.get(u32::from(DIST_EXTRA[d])) as usize;
            assert!(back <= out.len(), "inflate: distance too far back");
            let start = out.len() - back;
            for k in 0..len {
                out.push(out[start + k]);
            }
        }
    }
}

/// zlib stream → bytes (checks the Adler-32 trailer).
fn zlib_inflate(data: &[u8]) -> Vec<u8> {
    assert_eq!(data[0] & 0x0f, 8, "zlib: deflate method");
    assert_eq!((u16::from(data[0]) << 8 | u16::from(data[1])) % 31, 0, "zlib: header check");
    let mut b = Bits { data: &data[2..], pos: 0, buf: 0, cnt: 0 };
    let mut out = Vec::new();
    loop {
        let last = b.get(1);
        match b.get(2) {
            0 => {
                b.buf = 0;
                b.cnt = 0;
                let p = b.pos;
                let len = u16::from_le_bytes([b.data[p], b.data[p + 1]]) as usize;
                out.extend_from_slice(&b.data[p + 4..p + 4 + len]);
                b.pos = p + 4 + len;
            }
            1 => {
                let mut l = [0u8; 288];
                l[..144].fill(8);
                l[144..256].fill(9);
                l[256..280].fill(7);
                l[280..].fill(8);
                inflate_codes(&mut b, &mut out, &huffman(&l), &huffman(&[5u8; 30]));
            }
            2 => {
                let nlen = b.get(5) as usize + 257;
                let ndist = b.get(5) as usize + 1;
                let ncode = b.get(4) as usize + 4;
                const ORDER: [usize; 19] = [16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15];
                let mut cl = [0u8; 19];
                for &o in ORDER.iter().take(ncode) {
                    cl[o] = b.get(3) as u8;
                }
                let ch = huffman(&cl);
                let mut lengths = Vec::with_capacity(nlen + ndist);
                while lengths.len() < nlen + ndist {
                    let sym = decode(&mut b, &ch);
                    match sym {
                        0..=15 => lengths.push(sym as u8),
                        16 => {
                            let prev = *lengths.last().expect("inflate: repeat with no length");
                            for _ in 0..3 + b.get(2) {
                                lengths.push(prev);
                            }
                        }
                        17 => lengths.extend(std::iter::repeat_n(0, 3 + b.get(3) as usize)),
                        _ => lengths.extend(std::iter::repeat_n(0, 11 + b.get(7) as usize)),
                    }
                }
                let (ll, dl) = lengths.split_at(nlen);
                inflate_codes(&mut b, &mut out, &huffman(ll), &huffman(dl));
            }
            _ => panic!("inflate: bad block type"),
        }
        if last == 1 {
            break;
        }
    }
    let p = b.pos;
    let want = u32::from_be_bytes(b.data[p..p + 4].try_into().expect("zlib: Adler-32 trailer"));
    let (mut a1, mut a2) = (1u32, 0u32);
    for &x in &out {
        a1 = (a1 + u32::from(x)) % 65521;
        a2 = (a2 + a1) % 65521;
    }
    assert_eq!(want, (a2 << 16) | a1, "zlib: Adler-32");
    out
}

/// The decoded pixels of a PNG as RGB triples (8-bit RGB or RGBA, no interlace).
fn png_pixels(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let (w, h, _) = check_png(path);
    let b = std::fs::read(path).unwrap();
    let (mut i, mut z, mut bpp) = (8, Vec::new(), 3);
    while i + 12 <= b.len() {
        let len = u32::from_be_bytes(b[i..i + 4].try_into().unwrap()) as usize;
        match &b[i + 4..i + 8] {
            b"IHDR" => {
                bpp = if b[i + 17] == 6 { 4 } else { 3 };
                assert_eq!(b[i + 20], 0, "not interlaced");
            }
            b"IDAT" => z.extend_from_slice(&b[i + 8..i + 8 + len]),
            _ => {}
        }
        i += 12 + len;
    }
    let raw = zlib_inflate(&z);
    let stride = w as usize * bpp;
    assert_eq!(raw.len(), h as usize * (stride + 1), "{}: decoded size", path.display());
    let mut img = vec![0u8; h as usize * stride];
    for y in 0..h as usize {
        let f = raw[y * (stride + 1)];
        let line = &raw[y * (stride + 1) + 1..(y + 1) * (stride + 1)];
        for x in 0..stride {
            let a = if x >= bpp { i32::from(img[y * stride + x - bpp]) } else { 0 };
            let up = if y > 0 { i32::from(img[(y - 1) * stride + x]) } else { 0 };
            let c = if x >= bpp && y > 0 { i32::from(img[(y - 1) * stride + x - bpp]) } else { 0 };
            let pred = match f {
                0 => 0,
                1 => a,
                2 => up,
                3 => (a + up) / 2,
                4 => {
                    let p = a + up - c;
                    let (pa, pb, pc) = ((p - a).abs(), (p - up).abs(), (p - c).abs());
                    if pa <= pb && pa <= pc {
                        a
                    } else if pb <= pc {
                        up
                    } else {
                        c
                    }
                }
                _ => panic!("{}: bad filter type {f}", path.display()),
            };
            img[y * stride + x] = (i32::from(line[x]) + pred) as u8;
        }
    }
    let px = img.chunks(bpp).map(|p| [p[0], p[1], p[2]]).collect();
    (w, h, px)
}

fn hex_rgb(hex: &str) -> [u8; 3] {
    let v = u32::from_str_radix(&hex[1..], 16).unwrap();
    [(v >> 16) as u8, (v >> 8) as u8, v as u8]
}

/// A plotted figure, not a blank canvas: decodes the PNG and checks the share of ink and the
/// variety of colours (axes, anti-aliased text, curves); `colours` must each appear exactly.
fn check_png_figure(path: &Path, colours: &[&str]) {
    let (w, h, px) = png_pixels(path);
    assert!(w >= 800 && h >= 400, "{}: {w}×{h} is too small to read", path.display());
    let ink = px.iter().filter(|p| **p != [255, 255, 255]).count() as f64 / px.len() as f64;
    assert!(ink > 0.02 && ink < 0.8, "{}: {:.1} % non-white pixels", path.display(), 100.0 * ink);
    let distinct: std::collections::BTreeSet<[u8; 3]> = px.iter().copied().collect();
    assert!(distinct.len() > 50, "{}: only {} colours", path.display(), distinct.len());
    for hex in colours {
        assert!(distinct.contains(&hex_rgb(hex)), "{}: no pixel in case colour {hex}", path.display());
    }
    // The border rows and columns are white (nothing drawn off the edge).
    let white = |x: u32, y: u32| px[(y * w + x) as usize] == [255, 255, 255];
    assert!((0..w).all(|x| white(x, 0) && white(x, h - 1)), "{}: top/bottom edge clipped", path.display());
    assert!((0..h).all(|y| white(0, y) && white(w - 1, y)), "{}: left/right edge clipped", path.display());
}

#[test]
fn png_decoder_reads_a_known_image() {
    // 2×1 RGB: red, green; filter 0; stored (uncompressed) deflate block; CRCs computed here.
    let raw = [0u8, 255, 0, 0, 0, 255, 0];
    let mut z = vec![0x78, 0x01, 0x01, raw.len() as u8, 0, !(raw.len() as u8), 0xff];
    z.extend_from_slice(&raw);
    let (mut a1, mut a2) = (1u32, 0u32);
    for &x in &raw {
        a1 = (a1 + u32::from(x)) % 65521;
        a2 = (a2 + a1) % 65521;
    }
    z.extend_from_slice(&((a2 << 16) | a1).to_be_bytes());
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        c.extend_from_slice(&body);
        c.extend_from_slice(&crc32(&body).to_be_bytes());
        c
    };
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &[0, 0, 0, 2, 0, 0, 0, 1, 8, 2, 0, 0, 0]));
    png.extend(chunk(b"IDAT", &z));
    png.extend(chunk(b"IEND", &[]));
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("t.png");
    std::fs::write(&p, png).unwrap();
    assert_eq!(png_pixels(&p), (2, 1, vec![[255, 0, 0], [0, 255, 0]]));
    // Published CRC-32 check value.
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
}

/// Checks SVG structure and returns its text.
fn check_svg(path: &Path) -> String {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(s.starts_with("<svg "), "{}: starts with <svg", path.display());
    assert!(s.contains("xmlns=\"http://www.w3.org/2000/svg\""), "{}", path.display());
    assert!(s.trim_end().ends_with("</svg>"), "{}: ends with </svg>", path.display());
    let count = |t: &str| s.matches(t).count();
    assert_eq!(count("<text"), count("</text>"), "{}: balanced <text>", path.display());
    assert!(count("<text") >= 10, "{}: axis labels, ticks, title, legend", path.display());
    assert!(count("<polyline") + count("<path") + count("<polygon") >= 5, "{}: drawn data", path.display());
    assert!(s.contains("font-family=\"sans-serif\""), "{}", path.display());
    s
}

/// Case colours of the report (figures module, study order).
const CASE_HEX: [&str; 4] = ["#0072B2", "#E69F00", "#009E73", "#882255"];

fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    m.insert("report.md".to_owned(), std::fs::read(dir.join("report.md")).unwrap());
    for e in std::fs::read_dir(dir.join("figures")).unwrap() {
        let e = e.unwrap();
        m.insert(format!("figures/{}", e.file_name().to_string_lossy()), std::fs::read(e.path()).unwrap());
    }
    m
}

/// Every link target `](…)` of report.md, relative to DIR.
fn links(md: &str) -> Vec<String> {
    md.split("](").skip(1).map(|rest| rest.split(')').next().unwrap().to_owned()).collect()
}

fn check_referenced(dir: &Path, stems: &[String]) -> String {
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let targets = links(&md);
    for t in &targets {
        assert!(!t.starts_with('/') && !t.contains(".."), "relative link: {t}");
        assert!(dir.join(t).is_file(), "report.md links to a missing file {t}");
    }
    for stem in stems {
        let image = format!("](figures/{stem}.png)");
        assert!(md.lines().any(|l| l.starts_with("![") && l.ends_with(&image)), "{stem}.png embedded as an image");
        assert!(targets.contains(&format!("figures/{stem}.svg")), "{stem}.svg linked");
    }
    let on_disk: Vec<String> = std::fs::read_dir(dir.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for f in &on_disk {
        assert!(targets.contains(&format!("figures/{f}")), "figure {f} on disk but not in report.md");
    }
    md
}

fn smoke_stems() -> Vec<String> {
    let mut v = vec!["fig05_thickness".to_owned()];
    for kind in ["fig06_07_profiles", "fig08_rut95", "fig10_fatigue95", "fig_plrf_se"] {
        for l2 in ["3.5", "1"] {
            v.push(format!("{kind}_l2-{l2}"));
        }
    }
    v
}

#[test]
fn run_directory_report_has_every_figure_valid_referenced_and_deterministic() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("smoke");
    run_smoke(&dir);
    ok(&report(&dir));
    let stems = smoke_stems();
    for stem in &stems {
        let fig = dir.join("figures");
        let colours: &[&str] = if stem.starts_with("fig05") { &[] } else { &CASE_HEX };
        check_png_figure(&fig.join(format!("{stem}.png")), colours);
        let svg = check_svg(&fig.join(format!("{stem}.svg")));
        if stem.starts_with("fig08") || stem.starts_with("fig10") || stem.starts_with("fig06") {
            for hex in CASE_HEX {
                assert!(svg.contains(&format!("stroke=\"{hex}\"")), "{stem}: a line in case colour {hex}");
            }
        }
        if stem.starts_with("fig08") || stem.starts_with("fig10") {
            // Replicate bands: one shaded polygon per case (smoke has 3 replicates).
            assert!(svg.matches("<polygon").count() >= 4, "{stem}: replicate bands");
        }
    }
    assert_eq!(std::fs::read_dir(dir.join("figures")).unwrap().count(), 2 * stems.len(), "only the expected figures");
    let md = check_referenced(&dir, &stems);
    for needle in [
        "study `smoke`",
        "seed 20261213",
        "24 realizations",
        "## Lives per group",
        "## PLRF and SE per group",
        "## Comparison with the paper",
        "| minor road, L2 = 3.5 | case 1: PLRF (Eq 18) | 48.0 % |",
        "| minor road, L2 = 1 | case 0: SE (Eq 19) | 90.6 % |",
        "section 30 m long",
        "*How to read:*",
        "## Failed realizations",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle:?}");
    }
    assert!(!md.contains(dir.to_str().unwrap()), "no absolute paths in report.md");

    // Drawing again gives byte-identical report.md, SVGs and PNGs.
    let first = snapshot(&dir);
    ok(&report(&dir));
    let second = snapshot(&dir);
    assert_eq!(first.keys().collect::<Vec<_>>(), second.keys().collect::<Vec<_>>());
    for (k, v) in &first {
        assert!(second[k] == *v, "{k} differs between two reports of the same directory");
    }
}

#[test]
fn figures_come_from_the_parquet_files() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("smoke");
    run_smoke(&dir);
    ok(&report(&dir));
    let before = snapshot(&dir);

    // Double the rut columns of curves.parquet: the rut figures change, the fatigue ones do not.
    let path = store::whole_path(&dir, "curves");
    let (mut rows, meta) = store::read_table_with_meta::<CurveRow>(&path).unwrap();
    for r in &mut rows {
        r.rut_p95_median_mm *= 2.0;
        r.rut_p95_p05_mm *= 2.0;
        r.rut_p95_p95_mm *= 2.0;
    }
    store::write_whole(&dir, &rows, &TableMeta { study: meta.study, seed: meta.seed }).unwrap();
    ok(&report(&dir));
    let after = snapshot(&dir);
    for l2 in ["3.5", "1"] {
        let rut = format!("figures/fig08_rut95_l2-{l2}.svg");
        let fat = format!("figures/fig10_fatigue95_l2-{l2}.svg");
        assert!(before[&rut] != after[&rut], "{rut} must follow curves.parquet");
        assert!(before[&fat] == after[&fat], "{fat} must not change");
    }

    // A realization recorded as failed in its part is listed in report.md.
    let real = store::part_files(&dir, "realizations").unwrap().remove(0);
    let (mut rows, meta) = store::read_table_with_meta::<RealizationRow>(&real).unwrap();
    let key = rows[1].key().id();
    rows[1] = RealizationRow::failed(&rows[1].key(), rows[1].surface_seed, rows[1].thickness_seed, "solver | diverged");
    let meta = TableMeta { study: meta.study, seed: meta.seed };
    store::write_table(&real, "realizations/part-000000.parquet", &rows, &meta).unwrap();
    ok(&report(&dir));
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains(&format!("| `{key}` | solver \\| diverged |")), "failed realization listed:\n{md}");

    // A truncated profiles part: exit 2 naming that file.
    let part = store::part_files(&dir, "profiles").unwrap().remove(0);
    let bytes = std::fs::read(&part).unwrap();
    std::fs::write(&part, &bytes[..bytes.len() / 2]).unwrap();
    let o = report(&dir);
    assert_eq!(o.status.code(), Some(2), "stderr: {}", stderr(&o));
    assert!(stderr(&o).contains(part.file_name().unwrap().to_str().unwrap()), "names the part: {}", stderr(&o));
    std::fs::write(&part, &bytes).unwrap();

    // Deleting curves.parquet: exit 2 naming it.
    std::fs::remove_file(&path).unwrap();
    let o = report(&dir);
    assert_eq!(o.status.code(), Some(2), "stderr: {}", stderr(&o));
    assert!(stderr(&o).contains("curves.parquet"), "names the file: {}", stderr(&o));
    assert!(stderr(&o).lines().count() == 1, "one line: {}", stderr(&o));
}

#[test]
fn a_run_without_profiles_skips_figs_6_7_and_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("smoke");
    run_smoke(&dir);
    ok(&report(&dir));
    assert!(dir.join("figures/fig06_07_profiles_l2-1.png").is_file());
    std::fs::remove_dir_all(dir.join("profiles")).unwrap();
    ok(&report(&dir));
    let stems: Vec<String> = smoke_stems().into_iter().filter(|s| !s.starts_with("fig06")).collect();
    let md = check_referenced(&dir, &stems);
    assert!(md.contains("Figs 6–7 (surface profiles) skipped"), "the skip is explained");
    assert!(!dir.join("figures/fig06_07_profiles_l2-1.png").exists(), "stale figure removed");
}

#[test]
fn simulate_directory_report_has_single_history_figures() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("ws4");
    ok(&wlppm(&[
        "simulate",
        "studies/simplified_case.toml",
        "--case",
        "weak-spots",
        "--l2",
        "4",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
    ]));
    // Issue 28: its summary.json names the model-validity stop (which limits, when, how far past).
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let stop = &summary["validity_stop"];
    let limits: Vec<&str> =
        stop["reasons"].as_array().unwrap().iter().map(|r| r["measure"].as_str().unwrap()).collect();
    assert_eq!(limits, ["rut_p95_mm", "rut_max_mm"], "{stop}");
    for r in stop["reasons"].as_array().unwrap() {
        let (v, prev, past) =
            (r["value_mm"].as_f64().unwrap(), r["previous_mm"].as_f64().unwrap(), r["past_limit_mm"].as_f64().unwrap());
        assert!(past >= 0.0 && past <= v - prev, "overshoot within the stopping increment's growth: {r}");
    }
    assert!(stop["passes"].as_f64().unwrap() < 20.75e6);
    assert!(summary["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains("model-validity stop")));
    ok(&report(&dir));
    let stems: Vec<String> = ["fig05_thickness", "fig06_07_profiles_l2-4", "fig08_rut95_l2-4", "fig10_fatigue95_l2-4"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for stem in &stems {
        // Without a study copy the only case is the first in study order: the first colour.
        let colours: &[&str] = if stem.starts_with("fig05") { &[] } else { &CASE_HEX[..1] };
        check_png_figure(&dir.join("figures").join(format!("{stem}.png")), colours);
        let svg = check_svg(&dir.join("figures").join(format!("{stem}.svg")));
        if stem.starts_with("fig08") || stem.starts_with("fig10") {
            assert_eq!(svg.matches("<polygon").count(), 0, "{stem}: no replicate band for one realization");
        }
    }
    let md = check_referenced(&dir, &stems);
    assert!(!dir.join("figures/fig_plrf_se_l2-4.png").exists());
    for needle in [
        "One realization from `wlppm simulate`",
        "The PLRF/SE figure is skipped",
        "## Comparison with the paper",
        "local depression",
        "simplified case, L2 = 4",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle:?}");
    }
    let first = snapshot(&dir);
    ok(&report(&dir));
    assert!(first == snapshot(&dir), "a second report is byte-identical");
}

#[test]
fn report_errors_name_the_directory_or_file() {
    let tmp = tempfile::tempdir().unwrap();
    let missing: PathBuf = tmp.path().join("nope");
    let o = report(&missing);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nope"), "{}", stderr(&o));

    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = report(&empty);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("empty") && stderr(&o).contains("wlppm run"), "{}", stderr(&o));
    assert!(!empty.join("figures").exists() && !empty.join("report.md").exists(), "nothing written");
}

/// The simplified case study's report checks case 0 against the paper's "≈ 20 mm, about half
/// in the asphalt" on the case the paper states it for (no modulus degradation) and on case 0
/// with feedback; the acceptance bands (14–26 mm, 35–65 %) hold for the former.
#[test]
fn simplified_case_report_checks_case_0_without_and_with_feedback() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("sc");
    ok(&wlppm(&["run", "studies/simplified_case.toml", "--out", dir.to_str().unwrap(), "--quiet"]));
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    // `| setting | quantity | paper | ours | spread | verdict |` → the number in "ours".
    let ours = |l2: &str, quantity: &str| -> f64 {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| simplified case, L2 = {l2} | {quantity}")))
            .unwrap_or_else(|| panic!("no row L2 = {l2}, {quantity:?} in\n{md}"));
        let cell = row.split('|').nth(4).unwrap().trim();
        cell.split([' ', '%']).next().unwrap().parse().unwrap_or_else(|_| panic!("{row}"))
    };
    for l2 in ["1", "4"] {
        let no_fb = "case 0 without modulus feedback (static, uniform, flat)";
        let rut = ours(l2, &format!("{no_fb}: mean rut"));
        let share = ours(l2, &format!("{no_fb}: share of the mean rut in the asphalt"));
        assert!((14.0..=26.0).contains(&rut), "L2 = {l2}: {rut} mm");
        assert!((35.0..=65.0).contains(&share), "L2 = {l2}: {share} %");
        let with_fb = ours(l2, "case 0 with modulus feedback (static, uniform, flat): mean rut");
        assert!(with_fb > rut, "feedback softens the asphalt, so it can only add rut: {with_fb} vs {rut}");
    }
}
