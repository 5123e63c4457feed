//! `wgpu-sphere [OUT.png] [--size N] [--freq F] [--amp A] [--match-preview]`:
//! renders the bump-mapped sphere headless and writes a PNG (default
//! `wgpu-sphere.png`). `--match-preview` draws the picture of `wrinkle
//! preview shaders/ripples.bump --size N` with the options in
//! `wgpu_sphere::matching::PREVIEW_ARGS`.
//! Exit status 2 when there is no Vulkan adapter, 1 on any other error.

use wgpu_sphere::{Look, RenderError, RipplesParams, private_runtime_dir, render_look};

fn main() {
    if let Some(dir) = private_runtime_dir() {
        // SAFETY: still single-threaded: nothing else reads the environment yet.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
    if let Err((code, message)) = run() {
        eprintln!("error: {message}");
        std::process::exit(code);
    }
}

fn run() -> Result<(), (i32, String)> {
    let mut output = String::from("wgpu-sphere.png");
    let mut size = 512u32;
    let mut params = RipplesParams::default();
    let mut look = Look::Demo;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = |name: &str| {
            args.next()
                .ok_or_else(|| (1, format!("{name} needs a value")))
        };
        match arg.as_str() {
            "--size" => size = parse(&value("--size")?)?,
            "--freq" => params.freq = parse(&value("--freq")?)?,
            "--amp" => params.amp = parse(&value("--amp")?)?,
            "--match-preview" => look = Look::MatchPreview,
            _ if arg.starts_with('-') => return Err((1, format!("unknown option {arg}"))),
            _ => output = arg,
        }
    }
    let image = render_look(&params, size, look).map_err(|e| match e {
        RenderError::NoAdapter(_) => (2, e.to_string()),
        _ => (1, e.to_string()),
    })?;
    image
        .save(&output)
        .map_err(|e| (1, format!("cannot write {output}: {e}")))?;
    println!("wrote {output} ({size}x{size})");
    Ok(())
}

fn parse<T: std::str::FromStr>(text: &str) -> Result<T, (i32, String)> {
    text.parse()
        .map_err(|_| (1, format!("`{text}` is not a valid value")))
}
