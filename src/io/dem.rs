//! Elevation images in: 8- and 16-bit grayscale PNG (RGB by luminance),
//! the Terrarium and Mapbox Terrain-RGB encodings of web elevation tiles,
//! and single-band GeoTIFFs (32-bit float or integer samples, with their
//! pixel scale read and degrees converted to metres at the tile's
//! latitude), plus water masks.
//!
//! Voids (a GeoTIFF's nodata value, NaN, the −32768 of SRTM, a tile's
//! transparent pixels) are filled from their neighbours and reported. A
//! file that is not what its level says it is gives one line naming the
//! file and what was wrong.

use std::io::Cursor;
use std::path::Path;

use crate::sim::grid::raster_neighbours;
use crate::sim::level::{HeightEncoding, HeightSamples, MaskSamples};

/// Lowest and highest elevations on Earth a file may hold, metres (the
/// Challenger Deep and Everest, with a margin); outside them a tile is
/// misread and a GeoTIFF sample is a void.
pub const EARTH_RANGE: (f32, f32) = (-11_500.0, 9_000.0);

/// Most pixels an elevation image may have (an 8,192-pixel square: twice
/// the largest map's side), checked from the header before decoding.
pub const MAX_PIXELS: u64 = 8_192 * 8_192;

/// Reads an elevation image as `encoding` says; `gray_metres`: a grayscale
/// image's values are metres, not a picture to scale by a relief. The error
/// is one line naming the file.
pub fn read_elevation(
    path: &Path,
    encoding: HeightEncoding,
    gray_metres: bool,
) -> Result<HeightSamples, String> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| format!("heightmap {name}: cannot read: {e}"))?;
    let tiff = is_tiff(&bytes);
    let encoding = match encoding {
        HeightEncoding::Auto if tiff => HeightEncoding::GeoTiff,
        HeightEncoding::Auto => HeightEncoding::Gray,
        e => e,
    };
    let fail = |what: String| format!("heightmap {name}: {what}");
    match encoding {
        HeightEncoding::GeoTiff if !tiff => {
            Err(fail("labelled GeoTiff, but it is not a TIFF file".into()))
        }
        HeightEncoding::GeoTiff => geotiff(&bytes).map_err(fail),
        _ if tiff => Err(fail(format!(
            "labelled {encoding:?}, but it is a TIFF file (leave encoding out, or give GeoTiff)"
        ))),
        HeightEncoding::Gray => gray(&bytes, gray_metres).map_err(fail),
        HeightEncoding::Terrarium | HeightEncoding::TerrainRgb => {
            tile(&bytes, encoding).map_err(fail)
        }
        HeightEncoding::Auto => unreachable!("resolved above"),
    }
}

/// Reads a water mask: any image, light pixels (above half) are water.
pub fn read_mask(path: &Path) -> Result<MaskSamples, String> {
    let name = path.display();
    let bytes = std::fs::read(path).map_err(|e| format!("water mask {name}: cannot read: {e}"))?;
    let image = decode(&bytes).map_err(|e| format!("water mask {name}: {e}"))?;
    let gray = image.to_luma8();
    Ok(MaskSamples {
        width: gray.width(),
        height: gray.height(),
        water: gray.into_raw().into_iter().map(|v| v >= 128).collect(),
    })
}

fn is_tiff(bytes: &[u8]) -> bool {
    bytes.starts_with(b"II*\0")
        || bytes.starts_with(b"MM\0*")
        || bytes.starts_with(b"II+\0")
        || bytes.starts_with(b"MM\0+")
}

fn decode(bytes: &[u8]) -> Result<image::DynamicImage, String> {
    let reader = || {
        image::ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("not a readable image: {e}"))
    };
    let (w, h) = reader()?
        .into_dimensions()
        .map_err(|e| format!("not a readable image: {e}"))?;
    if w as u64 * h as u64 > MAX_PIXELS {
        return Err(format!(
            "image is {w}x{h} pixels (expected at most {MAX_PIXELS} in all)"
        ));
    }
    let image = reader()?
        .decode()
        .map_err(|e| format!("not a readable image: {e}"))?;
    if image.width() == 0 || image.height() == 0 {
        return Err("image has no pixels".into());
    }
    if image.width() as u64 * image.height() as u64 > MAX_PIXELS {
        return Err(format!(
            "image is {}x{} pixels (expected at most {MAX_PIXELS} in all)",
            image.width(),
            image.height()
        ));
    }
    Ok(image)
}

fn gray(bytes: &[u8], metres: bool) -> Result<HeightSamples, String> {
    let image = decode(bytes)?;
    let (width, height) = (image.width(), image.height());
    let values: Vec<f32> = if metres {
        // One unit, one metre: the stored integers as they are.
        use image::ColorType;
        match image.color() {
            ColorType::L8 | ColorType::La8 => image
                .to_luma8()
                .into_raw()
                .into_iter()
                .map(f32::from)
                .collect(),
            ColorType::L16 | ColorType::La16 => image
                .to_luma16()
                .into_raw()
                .into_iter()
                .map(f32::from)
                .collect(),
            _ => {
                return Err(
                    "terrain.metres reads a grayscale image, but this one has colour channels"
                        .into(),
                );
            }
        }
    } else {
        image
            .to_luma16()
            .into_raw()
            .into_iter()
            .map(f32::from)
            .collect()
    };
    let mut notes = Vec::new();
    if image.color().channel_count() >= 3 {
        let rgb = image.to_rgb8();
        if rgb.pixels().any(|p| p.0[0] != p.0[1] || p.0[1] != p.0[2]) {
            notes.push("heightmap: a colour image read by its luminance; if it is a Terrarium or Terrain-RGB tile, give its encoding".into());
        }
    }
    Ok(HeightSamples {
        width,
        height,
        values,
        metres,
        pixel_metres: None,
        notes,
    })
}

fn tile(bytes: &[u8], encoding: HeightEncoding) -> Result<HeightSamples, String> {
    let image = decode(bytes)?;
    let colour = image.color();
    if colour.channel_count() < 3 {
        return Err(format!(
            "labelled {encoding:?}, but it is a grayscale image ({encoding:?} tiles are RGB; give encoding: Gray)"
        ));
    }
    if colour.bytes_per_pixel() / colour.channel_count() != 1 {
        return Err(format!(
            "labelled {encoding:?}, but it has 16 bits a channel ({encoding:?} tiles have 8)"
        ));
    }
    let (width, height) = (image.width(), image.height());
    let rgba = image.to_rgba8();
    let mut all_gray = true;
    let mut void = Vec::new();
    let values: Vec<f32> = rgba
        .pixels()
        .enumerate()
        .map(|(i, p)| {
            let [r, g, b, a] = p.0;
            all_gray &= r == g && g == b;
            if a == 0 {
                void.push(i);
            }
            let (r, g, b) = (r as f64, g as f64, b as f64);
            (match encoding {
                HeightEncoding::Terrarium => r * 256.0 + g + b / 256.0 - 32768.0,
                _ => -10_000.0 + (r * 65536.0 + g * 256.0 + b) * 0.1,
            }) as f32
        })
        .collect();
    if all_gray {
        return Err(format!(
            "labelled {encoding:?}, but every pixel is gray (R = G = B): a grayscale heightmap saved as RGB? (give encoding: Gray)"
        ));
    }
    let mut samples = HeightSamples {
        width,
        height,
        values,
        metres: true,
        pixel_metres: None,
        notes: Vec::new(),
    };
    let mut voids = vec![false; samples.values.len()];
    for i in void {
        voids[i] = true;
    }
    let (lo, hi) = range(&samples.values, &voids);
    if lo < EARTH_RANGE.0 || hi > EARTH_RANGE.1 {
        let other = if encoding == HeightEncoding::Terrarium {
            "TerrainRgb"
        } else {
            "Terrarium"
        };
        return Err(format!(
            "labelled {encoding:?}, but it decodes to heights from {lo:.0} to {hi:.0} m, outside the Earth's {:.0} to {:.0} m (is it {other}, or a picture?)",
            EARTH_RANGE.0, EARTH_RANGE.1
        ));
    }
    fill_voids(&mut samples, &voids, "transparent pixels")?;
    Ok(samples)
}

fn range(values: &[f32], void: &[bool]) -> (f32, f32) {
    values
        .iter()
        .zip(void)
        .filter(|(_, v)| !**v)
        .fold((f32::MAX, f32::MIN), |(lo, hi), (&e, _)| {
            (lo.min(e), hi.max(e))
        })
}

/// GeoKey ids this reader understands.
const GT_MODEL_TYPE: u16 = 1024;
const GEOGRAPHIC_TYPE: u16 = 2048;
const PROJECTED_CS_TYPE: u16 = 3072;
const PROJ_LINEAR_UNITS: u16 = 3076;
/// GTModelTypeGeoKey: geographic (latitude and longitude in degrees).
const MODEL_GEOGRAPHIC: u16 = 2;

fn geotiff(bytes: &[u8]) -> Result<HeightSamples, String> {
    use tiff::decoder::{Decoder, DecodingResult, Limits};
    use tiff::tags::Tag;
    let bad = |e: tiff::TiffError| format!("not a readable TIFF: {e}");
    let mut limits = Limits::default();
    limits.decoding_buffer_size = (MAX_PIXELS * 8) as usize;
    let mut dec = Decoder::new(Cursor::new(bytes))
        .map_err(bad)?
        .with_limits(limits);
    let (width, height) = dec.dimensions().map_err(bad)?;
    if width == 0 || height == 0 {
        return Err("image has no pixels".into());
    }
    if width as u64 * height as u64 > MAX_PIXELS {
        return Err(format!(
            "image is {width}x{height} pixels (expected at most {MAX_PIXELS} in all)"
        ));
    }
    match dec.colortype().map_err(bad)? {
        tiff::ColorType::Gray(_) => {}
        other => {
            return Err(format!(
                "is a {other:?} TIFF; expected a single band of elevations"
            ));
        }
    }
    // An optional tag, converted as `convert` says.
    fn tag<T>(
        dec: &mut Decoder<Cursor<&[u8]>>,
        tag: Tag,
        convert: impl FnOnce(tiff::decoder::ifd::Value) -> tiff::TiffResult<T>,
    ) -> tiff::TiffResult<Option<T>> {
        dec.find_tag(tag)?.map(convert).transpose()
    }
    let scale = tag(&mut dec, Tag::ModelPixelScaleTag, |v| v.into_f64_vec()).map_err(bad)?;
    let tie = tag(&mut dec, Tag::ModelTiepointTag, |v| v.into_f64_vec()).map_err(bad)?;
    let keys = tag(&mut dec, Tag::GeoKeyDirectoryTag, |v| v.into_u16_vec())
        .map_err(bad)?
        .unwrap_or_default();
    let nodata = tag(&mut dec, Tag::GdalNodata, |v| v.into_string()).map_err(bad)?;
    let key = |id: u16| {
        keys.get(4..)
            .unwrap_or_default()
            .chunks_exact(4)
            .find(|k| k[0] == id && k[1] == 0)
            .map(|k| k[3])
    };
    let raw = dec.read_image().map_err(bad)?;
    let values: Vec<f32> = match raw {
        DecodingResult::F32(v) => v,
        DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::U32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::U8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f32::from).collect(),
        _ => return Err(
            "has a sample type this reader does not know (expected float or integer elevations)"
                .into(),
        ),
    };
    if values.len() != width as usize * height as usize {
        return Err(format!(
            "holds {} samples for {width}x{height} pixels (expected one band)",
            values.len()
        ));
    }
    let mut notes = Vec::new();
    let nodata_value = match nodata.as_deref().map(str::trim) {
        None | Some("") => None,
        Some(text) => Some(
            text.parse::<f64>()
                .map_err(|_| format!("its nodata value {text:?} (GDAL_NODATA) is not a number"))?
                as f32,
        ),
    };
    let voids: Vec<bool> = values
        .iter()
        .map(|&v| {
            !v.is_finite()
                || nodata_value.is_some_and(|n| v == n)
                || v < EARTH_RANGE.0
                || v > EARTH_RANGE.1
        })
        .collect();
    let pixel_metres = match &scale {
        Some(s) if s.len() >= 2 && s[0] > 0.0 && s[1] > 0.0 => {
            let geographic = match key(GT_MODEL_TYPE) {
                Some(m) => m == MODEL_GEOGRAPHIC,
                // No model type: a geographic system named, and no projected one.
                None => key(GEOGRAPHIC_TYPE).is_some() && key(PROJECTED_CS_TYPE).is_none(),
            };
            if keys.is_empty() && s[0] < 0.01 {
                notes.push(format!(
                    "heightmap: the GeoTIFF has no GeoKeys and a pixel scale of {} (degrees?); read as metres: give terrain.metres_per_pixel if it is wrong",
                    s[0]
                ));
            }
            if geographic {
                // Degrees: metres at the tile's middle latitude.
                let top = tie
                    .as_ref()
                    .filter(|t| t.len() >= 6)
                    .map(|t| t[4] + t[1] * s[1]);
                let Some(top) = top else {
                    return Err("has geographic coordinates but no tie point (ModelTiepointTag) to place its latitude".into());
                };
                let lat = top - s[1] * height as f64 / 2.0;
                if !(-85.0..=85.0).contains(&lat) {
                    return Err(format!(
                        "its middle latitude {lat:.3} degrees is off the map (expected -85 to 85)"
                    ));
                }
                let phi = lat.to_radians();
                // libm: the same figure on every platform (it sets the map's size).
                let per_lat =
                    111_132.92 - 559.82 * libm::cos(2.0 * phi) + 1.175 * libm::cos(4.0 * phi);
                let per_lon = 111_412.84 * libm::cos(phi) - 93.5 * libm::cos(3.0 * phi);
                let m = (s[0] * per_lon, s[1] * per_lat);
                notes.push(format!(
                    "heightmap: geographic pixels of {:.2}\" x {:.2}\" read at latitude {lat:.3}: {:.1} m across, {:.1} m down",
                    s[0] * 3600.0,
                    s[1] * 3600.0,
                    m.0,
                    m.1
                ));
                Some(m)
            } else {
                let unit = match key(PROJ_LINEAR_UNITS) {
                    None | Some(9001) => 1.0,
                    Some(9002) => 0.3048,
                    Some(9003) => 1200.0 / 3937.0,
                    Some(other) => {
                        return Err(format!(
                            "its projected linear unit (EPSG {other}) is not metres or feet"
                        ));
                    }
                };
                Some((s[0] * unit, s[1] * unit))
            }
        }
        Some(s) => {
            return Err(format!(
                "its pixel scale (ModelPixelScaleTag) {s:?} is not two positive sizes"
            ));
        }
        None => {
            notes.push("heightmap: the GeoTIFF gives no pixel scale (ModelPixelScaleTag); give terrain.metres_per_pixel".into());
            None
        }
    };
    let mut samples = HeightSamples {
        width,
        height,
        values,
        metres: true,
        pixel_metres,
        notes,
    };
    fill_voids(&mut samples, &voids, "nodata pixels")?;
    Ok(samples)
}

/// Fills the void pixels from their neighbours: in rings inward from the
/// valid data, each void pixel takes the mean of its already known
/// 4-neighbours (one order on every machine); a note says how many.
pub fn fill_voids(samples: &mut HeightSamples, void: &[bool], what: &str) -> Result<(), String> {
    let n = void.iter().filter(|v| **v).count();
    if n == 0 {
        return Ok(());
    }
    if n == void.len() {
        return Err(format!(
            "has no valid elevations (every pixel is one of its {what})"
        ));
    }
    let (w, h) = (samples.width as usize, samples.height as usize);
    let mut known: Vec<bool> = void.iter().map(|v| !v).collect();
    let mut ring: Vec<usize> = (0..w * h)
        .filter(|&i| !known[i] && raster_neighbours(i, w, h).any(|j| known[j]))
        .collect();
    while !ring.is_empty() {
        let values: Vec<f32> = ring
            .iter()
            .map(|&i| {
                let (sum, count) = raster_neighbours(i, w, h)
                    .filter(|&j| known[j])
                    .fold((0.0f64, 0u32), |(s, c), j| {
                        (s + samples.values[j] as f64, c + 1)
                    });
                (sum / count as f64) as f32
            })
            .collect();
        for (&i, v) in ring.iter().zip(values) {
            samples.values[i] = v;
            known[i] = true;
        }
        let mut next: Vec<usize> = ring
            .iter()
            .flat_map(|&i| raster_neighbours(i, w, h))
            .filter(|&j| !known[j])
            .collect();
        next.sort_unstable();
        next.dedup();
        ring = next;
    }
    samples.notes.push(format!(
        "heightmap: {n} void pixels ({what}, {:.1} % of the image) filled from their neighbours",
        100.0 * n as f64 / void.len() as f64
    ));
    Ok(())
}
