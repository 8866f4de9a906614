//! Letterbox: fit an RGB image into the model's fixed input without distorting it.
//!
//! Owns [`Letterbox`] (the scale and padding of one image, and their undo) and [`letterbox_rgb8`]
//! (resize, pad with gray 114, RGB / 255, NCHW), following ultralytics' `LetterBox` (center
//! padding, `round(d -+ 0.1)` for the two sides) and `scale_boxes`. Does not own the model or the
//! output decoding.

/// The gray of the padding, as ultralytics and YOLOv5 use it.
pub const PAD_GRAY: u8 = 114;

/// How one image was placed into the model input: `x' = x * scale + pad_left_px`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Letterbox {
    /// r = min(W / w, H / h): input pixels per image pixel.
    pub scale: f64,
    pub pad_left_px: usize,
    pub pad_top_px: usize,
    /// The resized image inside the input, before padding.
    pub resized_width_px: usize,
    pub resized_height_px: usize,
    pub image_width_px: usize,
    pub image_height_px: usize,
    pub input_width_px: usize,
    pub input_height_px: usize,
}

impl Letterbox {
    /// The placement of a `image_width_px x image_height_px` image into the input.
    pub fn new(
        image_width_px: usize,
        image_height_px: usize,
        input_width_px: usize,
        input_height_px: usize,
    ) -> Letterbox {
        let scale = (input_height_px as f64 / image_height_px as f64)
            .min(input_width_px as f64 / image_width_px as f64);
        let resized_width_px =
            ((image_width_px as f64 * scale).round() as usize).min(input_width_px);
        let resized_height_px =
            ((image_height_px as f64 * scale).round() as usize).min(input_height_px);
        let dw = (input_width_px - resized_width_px) as f64 / 2.0;
        let dh = (input_height_px - resized_height_px) as f64 / 2.0;
        Letterbox {
            scale,
            pad_left_px: (dw - 0.1).round().max(0.0) as usize,
            pad_top_px: (dh - 0.1).round().max(0.0) as usize,
            resized_width_px,
            resized_height_px,
            image_width_px,
            image_height_px,
            input_width_px,
            input_height_px,
        }
    }

    /// Input pixel coordinates of image point (x, y).
    pub fn to_input(&self, x_px: f64, y_px: f64) -> (f64, f64) {
        (
            x_px * self.scale + self.pad_left_px as f64,
            y_px * self.scale + self.pad_top_px as f64,
        )
    }

    /// Image pixel coordinates of input point (x', y'): `x = (x' - pad) / r`.
    pub fn to_image(&self, x_input_px: f64, y_input_px: f64) -> (f64, f64) {
        (
            (x_input_px - self.pad_left_px as f64) / self.scale,
            (y_input_px - self.pad_top_px as f64) / self.scale,
        )
    }
}

/// The model input for an RGB image (`width_px * height_px * 3` bytes, rows packed): bilinear
/// resize (pixel centres aligned, as OpenCV's `INTER_LINEAR`; rounded back to 8 bits, so the
/// model sees what an 8-bit pipeline would), padding with [`PAD_GRAY`], then RGB / 255 as
/// planar NCHW `[1, 3, H, W]`. The caller checks the buffer size.
pub fn letterbox_rgb8(
    rgb: &[u8],
    width_px: usize,
    height_px: usize,
    input_width_px: usize,
    input_height_px: usize,
) -> (Vec<f32>, Letterbox) {
    let lb = Letterbox::new(width_px, height_px, input_width_px, input_height_px);
    let plane = input_width_px * input_height_px;
    let mut nchw = vec![PAD_GRAY as f32 / 255.0; 3 * plane];
    let (rw, rh) = (lb.resized_width_px, lb.resized_height_px);
    if rw == 0 || rh == 0 || width_px == 0 || height_px == 0 {
        return (nchw, lb);
    }
    // Source coordinate and weight of each output column / row (half-pixel centres).
    let taps = |out: usize, src: usize| -> Vec<(usize, usize, f32)> {
        let ratio = src as f64 / out as f64;
        (0..out)
            .map(|o| {
                let s = ((o as f64 + 0.5) * ratio - 0.5).clamp(0.0, (src - 1) as f64);
                let i0 = s.floor() as usize;
                let i1 = (i0 + 1).min(src - 1);
                (i0, i1, (s - i0 as f64) as f32)
            })
            .collect()
    };
    let cols = taps(rw, width_px);
    let rows = taps(rh, height_px);
    let px = |col: usize, row: usize, ch: usize| rgb[(row * width_px + col) * 3 + ch] as f32;
    for (oy, &(r0, r1, fy)) in rows.iter().enumerate() {
        for (ox, &(c0, c1, fx)) in cols.iter().enumerate() {
            let dst = (oy + lb.pad_top_px) * input_width_px + ox + lb.pad_left_px;
            for ch in 0..3 {
                let top = px(c0, r0, ch) * (1.0 - fx) + px(c1, r0, ch) * fx;
                let bottom = px(c0, r1, ch) * (1.0 - fx) + px(c1, r1, ch) * fx;
                let v = (top * (1.0 - fy) + bottom * fy).round().clamp(0.0, 255.0);
                nchw[ch * plane + dst] = v / 255.0;
            }
        }
    }
    (nchw, lb)
}

/// `src` (RGB, `width_px * height_px * 3` bytes) max-pooled to `out_width_px x out_height_px`:
/// each output pixel is the channel-wise max of the source pixels that fall in it (source pixel
/// (col, row) goes to (col * out_w / w, row * out_h / h)), so a tube one source pixel wide still
/// lights its output pixel. What `sitescan sim dataset` makes its training images with.
pub fn max_pool_rgb8(
    src: &[u8],
    width_px: usize,
    height_px: usize,
    out_width_px: usize,
    out_height_px: usize,
) -> Vec<u8> {
    let (ow, oh) = (out_width_px.max(1), out_height_px.max(1));
    let mut out = vec![0u8; ow * oh * 3];
    for row in 0..height_px {
        let r = row * oh / height_px.max(1);
        for col in 0..width_px {
            let c = col * ow / width_px.max(1);
            let (o, i) = ((r * ow + c) * 3, (row * width_px + col) * 3);
            if let (Some(dst), Some(px)) = (out.get_mut(o..o + 3), src.get(i..i + 3)) {
                for k in 0..3 {
                    dst[k] = dst[k].max(px[k]);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_one_pixel_tube_still_lights_its_pixel_after_pooling() {
        // 1200 x 1200 px with one lit column (x = 601) and one lit pixel, pooled to 320.
        let n = 1200;
        let mut src = vec![0u8; n * n * 3];
        for row in 0..n {
            src[(row * n + 601) * 3] = 200;
        }
        src[(7 * n + 9) * 3 + 2] = 90;
        let out = max_pool_rgb8(&src, n, n, 320, 320);
        assert_eq!(out.len(), 320 * 320 * 3);
        let col = 601 * 320 / n;
        assert!((0..320).all(|r| out[(r * 320 + col) * 3] == 200));
        assert_eq!(out[(320 + 2) * 3 + 2], 90);
        let lit = out.chunks(3).filter(|p| p[0] > 0).count();
        assert_eq!(lit, 320, "the column and nothing else");
    }

    #[test]
    fn a_wide_image_is_centred_with_gray_bars_above_and_below() {
        // 8 x 4 white image into 4 x 4: r = 0.5, resized 4 x 2, one gray row above and below.
        let rgb = vec![255u8; 8 * 4 * 3];
        let (nchw, lb) = letterbox_rgb8(&rgb, 8, 4, 4, 4);
        assert_eq!(lb.scale, 0.5);
        assert_eq!((lb.pad_left_px, lb.pad_top_px), (0, 1));
        assert_eq!((lb.resized_width_px, lb.resized_height_px), (4, 2));
        let gray = 114.0 / 255.0;
        for ch in 0..3 {
            let plane = &nchw[ch * 16..(ch + 1) * 16];
            assert!(plane[..4].iter().all(|&v| v == gray), "top bar is gray");
            assert!(plane[4..12].iter().all(|&v| v == 1.0), "the image is white");
            assert!(plane[12..].iter().all(|&v| v == gray), "bottom bar is gray");
        }
    }

    #[test]
    fn channels_stay_in_rgb_order_and_planar() {
        // One red-ish pixel, same size as the input: no resize, no padding.
        let rgb = vec![10u8, 20, 30];
        let (nchw, lb) = letterbox_rgb8(&rgb, 1, 1, 1, 1);
        assert_eq!(lb.scale, 1.0);
        assert_eq!(nchw, vec![10.0 / 255.0, 20.0 / 255.0, 30.0 / 255.0]);
    }

    #[test]
    fn undoing_the_letterbox_gives_back_the_image_point() {
        for (w, h, iw, ih) in [
            (600, 400, 320, 320),
            (300, 700, 640, 640),
            (320, 320, 320, 320),
        ] {
            let lb = Letterbox::new(w, h, iw, ih);
            for (x, y) in [(0.0, 0.0), (w as f64, h as f64), (123.25, 77.5)] {
                let (xi, yi) = lb.to_input(x, y);
                assert!(xi >= 0.0 && xi <= iw as f64 && yi >= 0.0 && yi <= ih as f64);
                let (xb, yb) = lb.to_image(xi, yi);
                assert!(
                    (xb - x).abs() < 1e-9 && (yb - y).abs() < 1e-9,
                    "{w}x{h}: {x},{y}"
                );
            }
        }
        // 600 x 400 into 320: r = 0.5333, resized 320 x 213, 107 rows of padding: 53 above.
        let lb = Letterbox::new(600, 400, 320, 320);
        assert_eq!((lb.resized_width_px, lb.resized_height_px), (320, 213));
        assert_eq!((lb.pad_left_px, lb.pad_top_px), (0, 53));
    }
}
