//! A tiny 5×7 bitmap font for labelling images (upper-case letters, digits
//! and a little punctuation; lower case is drawn upper case, anything else
//! as `?`).

/// Glyph cell: 5 columns and 7 rows of ink, plus one column of spacing.
pub const GLYPH_W: u32 = 5;
pub const GLYPH_H: u32 = 7;
const ADVANCE: u32 = GLYPH_W + 1;

/// Rows top to bottom; bit 4 is the leftmost column.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        'A' => [14, 17, 17, 31, 17, 17, 17],
        'B' => [30, 17, 17, 30, 17, 17, 30],
        'C' => [14, 17, 16, 16, 16, 17, 14],
        'D' => [30, 17, 17, 17, 17, 17, 30],
        'E' => [31, 16, 16, 30, 16, 16, 31],
        'F' => [31, 16, 16, 30, 16, 16, 16],
        'G' => [14, 17, 16, 23, 17, 17, 15],
        'H' => [17, 17, 17, 31, 17, 17, 17],
        'I' => [14, 4, 4, 4, 4, 4, 14],
        'J' => [7, 2, 2, 2, 2, 18, 12],
        'K' => [17, 18, 20, 24, 20, 18, 17],
        'L' => [16, 16, 16, 16, 16, 16, 31],
        'M' => [17, 27, 21, 21, 17, 17, 17],
        'N' => [17, 17, 25, 21, 19, 17, 17],
        'O' => [14, 17, 17, 17, 17, 17, 14],
        'P' => [30, 17, 17, 30, 16, 16, 16],
        'Q' => [14, 17, 17, 17, 21, 18, 13],
        'R' => [30, 17, 17, 30, 20, 18, 17],
        'S' => [15, 16, 16, 14, 1, 1, 30],
        'T' => [31, 4, 4, 4, 4, 4, 4],
        'U' => [17, 17, 17, 17, 17, 17, 14],
        'V' => [17, 17, 17, 17, 17, 10, 4],
        'W' => [17, 17, 17, 21, 21, 21, 10],
        'X' => [17, 17, 10, 4, 10, 17, 17],
        'Y' => [17, 17, 10, 4, 4, 4, 4],
        'Z' => [31, 1, 2, 4, 8, 16, 31],
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        ' ' => [0; 7],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        ',' => [0, 0, 0, 0, 12, 4, 8],
        ':' => [0, 12, 12, 0, 12, 12, 0],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '+' => [0, 4, 4, 31, 4, 4, 0],
        '=' => [0, 0, 31, 0, 31, 0, 0],
        '_' => [0, 0, 0, 0, 0, 0, 31],
        '(' => [2, 4, 8, 8, 8, 4, 2],
        ')' => [8, 4, 2, 2, 2, 4, 8],
        '/' => [1, 1, 2, 4, 8, 16, 16],
        _ => [14, 17, 1, 2, 4, 0, 4],
    }
}

/// Width in pixels of `text` drawn at `scale` (no trailing spacing).
pub fn text_width(text: &str, scale: u32) -> u32 {
    let n = text.chars().count() as u32;
    if n == 0 { 0 } else { (n * ADVANCE - 1) * scale }
}

/// Height in pixels of one line at `scale`.
pub fn text_height(scale: u32) -> u32 {
    GLYPH_H * scale
}

/// An RGB8 canvas, row-major, 3 bytes a pixel.
pub struct Canvas<'a> {
    pub rgb: &'a mut [u8],
    pub width: u32,
    pub height: u32,
}

impl Canvas<'_> {
    fn put(&mut self, x: i64, y: i64, color: [u8; 3]) {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        if let Some(px) = self.rgb.get_mut(i..i + 3) {
            px.copy_from_slice(&color);
        }
    }

    /// Darkens a rectangle towards black by `amount` ∈ [0, 1] (clipped).
    pub fn shade_rect(&mut self, x: i64, y: i64, w: u32, h: u32, amount: f32) {
        let keep = (1.0 - amount).clamp(0.0, 1.0);
        for yy in y.max(0)..(y + i64::from(h)).min(i64::from(self.height)) {
            for xx in x.max(0)..(x + i64::from(w)).min(i64::from(self.width)) {
                let i = 3 * (yy as usize * self.width as usize + xx as usize);
                if let Some(px) = self.rgb.get_mut(i..i + 3) {
                    for c in px {
                        *c = (f32::from(*c) * keep + 0.5) as u8;
                    }
                }
            }
        }
    }

    /// Draws `text` with its top-left corner at (x, y), clipped.
    pub fn draw_text(&mut self, x: i64, y: i64, text: &str, scale: u32, color: [u8; 3]) {
        let scale = scale.max(1);
        for (k, c) in text.chars().enumerate() {
            let gx = x + (k as i64) * i64::from(ADVANCE * scale);
            for (row, bits) in glyph(c).iter().enumerate() {
                for col in 0..GLYPH_W {
                    if bits & (1 << (GLYPH_W - 1 - col)) == 0 {
                        continue;
                    }
                    for dy in 0..scale {
                        for dx in 0..scale {
                            self.put(
                                gx + i64::from(col * scale + dx),
                                y + (row as i64) * i64::from(scale) + i64::from(dy),
                                color,
                            );
                        }
                    }
                }
            }
        }
    }

    /// White text on a darkened box, `margin` pixels from the top-left.
    pub fn label(&mut self, text: &str, scale: u32, margin: u32) {
        let pad = 2 * scale;
        let w = text_width(text, scale) + 2 * pad;
        let h = text_height(scale) + 2 * pad;
        let (x, y) = (i64::from(margin), i64::from(margin));
        self.shade_rect(x, y, w, h, 0.6);
        self.draw_text(
            x + i64::from(pad),
            y + i64::from(pad),
            text,
            scale,
            [255, 255, 255],
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_ink_inside_the_measured_box() {
        let (w, h) = (40u32, 12u32);
        let mut rgb = vec![0u8; (3 * w * h) as usize];
        let mut canvas = Canvas {
            rgb: &mut rgb,
            width: w,
            height: h,
        };
        canvas.draw_text(1, 1, "HH", 1, [255, 255, 255]);
        let lit: Vec<(u32, u32)> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| rgb[(3 * (y * w + x)) as usize] == 255)
            .collect();
        assert!(!lit.is_empty());
        let max_x = lit.iter().map(|p| p.0).max().unwrap_or(0);
        assert_eq!(max_x, text_width("HH", 1));
        assert!(lit.iter().all(|p| p.1 >= 1 && p.1 < 1 + GLYPH_H));
    }
}
