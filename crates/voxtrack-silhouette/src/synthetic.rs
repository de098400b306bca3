//! A small seeded synthetic scene for tests, benchmarks and the quality example: a textured
//! static background, a walking person-like figure (the truth), and optional illumination
//! drift, sensor noise, a moving cast shadow and a distractor object that appears and stays.
//!
//! This is a local stand-in for `voxtrack-synth` (which renders a skinned avatar with a
//! calibrated rig); it exists so that this crate's tests and benches need no other stage.

use voxtrack_core::{Mask, RgbImage};

/// What the scene contains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneConfig {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Seed of the texture, the motion phase and the noise.
    pub seed: u64,
    /// Relative amplitude of the global illumination drift (0.2 = ±20 %).
    pub drift_amplitude: f32,
    /// Period of the drift, frames.
    pub drift_period_frames: f32,
    /// Standard deviation of the sensor noise, levels.
    pub noise_sigma: f32,
    /// Render a cast shadow beside the figure's feet (not part of the truth).
    pub shadow: bool,
    /// Frame at which a distractor box appears and stays (not part of the truth).
    pub distractor_frame: Option<usize>,
}

impl SceneConfig {
    /// A VGA scene with everything switched off except a little noise.
    pub fn vga(seed: u64) -> Self {
        Self {
            width: 640,
            height: 480,
            seed,
            drift_amplitude: 0.0,
            drift_period_frames: 300.0,
            noise_sigma: 2.0,
            shadow: false,
            distractor_frame: None,
        }
    }

    /// Every disturbance on: ±20 % drift, noise σ = 6, shadow, distractor at frame 60.
    pub fn hard(width: usize, height: usize, seed: u64) -> Self {
        Self {
            width,
            height,
            seed,
            drift_amplitude: 0.2,
            drift_period_frames: 300.0,
            noise_sigma: 6.0,
            shadow: true,
            distractor_frame: Some(60),
        }
    }
}

/// SplitMix64: small, seeded, good enough for texture and noise.
#[derive(Debug, Clone)]
pub struct SplitMix(u64);

impl SplitMix {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Approximately standard normal (sum of four 16-bit uniforms, Irwin–Hall).
    pub fn normal(&mut self) -> f32 {
        let r = self.next_u64();
        let sum: u32 = (0..4).map(|i| ((r >> (16 * i)) & 0xFFFF) as u32).sum();
        // Mean 2·65535, variance 4·65536²/12.
        (sum as f32 - 131_070.0) / 37_837.0
    }
}

/// An axis-aligned ellipse.
#[derive(Debug, Clone, Copy)]
struct Ellipse {
    cx: f32,
    cy: f32,
    rx: f32,
    ry: f32,
}

impl Ellipse {
    fn contains(&self, x: f32, y: f32) -> bool {
        let dx = (x - self.cx) / self.rx;
        let dy = (y - self.cy) / self.ry;
        dx * dx + dy * dy <= 1.0
    }
}

/// One camera's view of the synthetic scene.
#[derive(Debug, Clone)]
pub struct SyntheticScene {
    config: SceneConfig,
    camera: usize,
    background: Vec<[f32; 3]>,
}

/// Colours of the figure (shirt, trousers, skin), levels.
const SHIRT: [f32; 3] = [185.0, 55.0, 50.0];
const TROUSERS: [f32; 3] = [40.0, 45.0, 105.0];
const SKIN: [f32; 3] = [215.0, 165.0, 135.0];
const DISTRACTOR: [f32; 3] = [50.0, 150.0, 70.0];
/// Brightness factor inside the cast shadow.
const SHADOW_FACTOR: f32 = 0.6;

impl SyntheticScene {
    /// The scene seen by camera `camera` (texture and motion phase depend on it).
    pub fn new(config: SceneConfig, camera: usize) -> Self {
        let (w, h) = (config.width, config.height);
        let mut rng = SplitMix::new(config.seed ^ (camera as u64).wrapping_mul(0xA24B_AED4_963E_E407));
        let phase = camera as f32 * 1.3;
        let mut background = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let (xf, yf) = (x as f32, y as f32);
                let texture = (rng.next_u64() % 17) as f32 - 8.0;
                let c = if yf > h as f32 * 0.6 {
                    // Floor tiles.
                    let tile = ((x / 40 + y / 40) % 2) as f32 * 25.0;
                    [120.0 + tile, 110.0 + tile, 95.0 + tile]
                } else {
                    // Wall with smooth colour variation.
                    [
                        140.0 + 40.0 * (xf / 53.0 + phase).sin(),
                        150.0 + 30.0 * (yf / 41.0 + phase).cos(),
                        160.0 + 35.0 * ((xf + yf) / 67.0).sin(),
                    ]
                };
                background.push([c[0] + texture, c[1] + texture, c[2] + texture]);
            }
        }
        Self { config, camera, background }
    }

    /// The settings.
    pub fn config(&self) -> &SceneConfig {
        &self.config
    }

    fn gain(&self, frame: usize) -> f32 {
        let t = frame as f32 / self.config.drift_period_frames * std::f32::consts::TAU;
        1.0 + self.config.drift_amplitude * t.sin()
    }

    /// The figure's parts at `frame`: (shape, colour).
    fn figure(&self, frame: usize) -> [(Ellipse, [f32; 3]); 7] {
        let (w, h) = (self.config.width as f32, self.config.height as f32);
        let t = frame as f32;
        let phase = self.camera as f32 * 0.9;
        let cx = w * (0.5 + 0.3 * (t / 70.0 + phase).sin());
        let s = h / 480.0;
        let feet = h * 0.92;
        let swing = 25.0 * s * (t / 6.0).sin();
        let hip = feet - 150.0 * s;
        let torso = Ellipse { cx, cy: hip - 70.0 * s, rx: 38.0 * s, ry: 80.0 * s };
        let head = Ellipse { cx, cy: hip - 175.0 * s, rx: 22.0 * s, ry: 27.0 * s };
        let leg_l =
            Ellipse { cx: cx - 14.0 * s + swing * 0.5, cy: hip + 75.0 * s, rx: 15.0 * s, ry: 78.0 * s };
        let leg_r =
            Ellipse { cx: cx + 14.0 * s - swing * 0.5, cy: hip + 75.0 * s, rx: 15.0 * s, ry: 78.0 * s };
        let arm_l =
            Ellipse { cx: cx - 45.0 * s - swing * 0.3, cy: hip - 80.0 * s, rx: 10.0 * s, ry: 62.0 * s };
        let arm_r =
            Ellipse { cx: cx + 45.0 * s + swing * 0.3, cy: hip - 80.0 * s, rx: 10.0 * s, ry: 62.0 * s };
        let pelvis = Ellipse { cx, cy: hip, rx: 32.0 * s, ry: 22.0 * s };
        [
            (torso, SHIRT),
            (head, SKIN),
            (leg_l, TROUSERS),
            (leg_r, TROUSERS),
            (arm_l, SHIRT),
            (arm_r, SHIRT),
            (pelvis, TROUSERS),
        ]
    }

    /// The empty scene at frame 0 lighting, with noise drawn from `noise_seed`.
    pub fn background_plate(&self, noise_seed: u64) -> RgbImage {
        let mut image = RgbImage::new(self.config.width, self.config.height);
        let mut rng = SplitMix::new(noise_seed ^ self.config.seed);
        for (px, b) in image.as_raw_mut().chunks_exact_mut(3).zip(&self.background) {
            for c in 0..3 {
                px[c] = to_u8(b[c] + self.config.noise_sigma * rng.normal());
            }
        }
        image
    }

    /// Renders `frame` into `image` and its truth (the figure only) into `truth`; both are
    /// resized when their size differs from the scene's.
    pub fn render(&self, frame: usize, image: &mut RgbImage, truth: &mut Mask) {
        let (w, h) = (self.config.width, self.config.height);
        if (image.width(), image.height()) != (w, h) {
            *image = RgbImage::new(w, h);
        }
        if (truth.width(), truth.height()) != (w, h) {
            *truth = Mask::new(w, h);
        }
        truth.clear();
        let gain = self.gain(frame);
        let parts = self.figure(frame);
        let s = h as f32 / 480.0;
        let feet_x = parts[0].0.cx;
        let shadow = Ellipse { cx: feet_x + 70.0 * s, cy: h as f32 * 0.93, rx: 65.0 * s, ry: 14.0 * s };
        let distractor_on = self.config.distractor_frame.is_some_and(|f| frame >= f);
        let (dx0, dx1, dy0, dy1) = (w / 12, w / 12 + w / 10, h * 2 / 3, h * 2 / 3 + h / 8);
        let mut rng = SplitMix::new(
            self.config.seed
                ^ (frame as u64).wrapping_mul(0x2545_F491_4F6C_DD1D)
                ^ (self.camera as u64) << 48,
        );
        let raw = image.as_raw_mut();
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let (xf, yf) = (x as f32, y as f32);
                let mut c = self.background[i];
                if self.config.shadow && shadow.contains(xf, yf) {
                    c = [c[0] * SHADOW_FACTOR, c[1] * SHADOW_FACTOR, c[2] * SHADOW_FACTOR];
                }
                if distractor_on && (dx0..dx1).contains(&x) && (dy0..dy1).contains(&y) {
                    c = DISTRACTOR;
                }
                if let Some((_, colour)) = parts.iter().find(|(e, _)| e.contains(xf, yf)) {
                    c = *colour;
                    truth.set(x, y, true);
                }
                for (k, value) in c.iter().enumerate() {
                    raw[3 * i + k] = to_u8(value * gain + self.config.noise_sigma * rng.normal());
                }
            }
        }
    }
}

fn to_u8(v: f32) -> u8 {
    v.round().clamp(0.0, 255.0) as u8
}
