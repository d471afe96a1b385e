//! Build steps that need no system tools beyond the Rust toolchain, and one that uses npm when
//! it is there:
//! - the gRPC code from `proto/`, with protox (a pure-Rust protobuf compiler: no `protoc`);
//!   the descriptor set is kept for server reflection;
//! - the web dashboard from `clients/web` (`npm ci` + `vite build` in `OUT_DIR`), embedded in
//!   the binary. Without npm (or with `URMOTION_SKIP_WEB=1`) the server still builds and `/`
//!   says how to get the dashboard.
#![allow(clippy::print_stdout)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    build_grpc(&out)?;
    build_web(&out)?;
    Ok(())
}

fn build_grpc(out: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let proto = "proto/urmotion/v1/motion.proto";
    println!("cargo:rerun-if-changed={proto}");
    let descriptors = protox::compile([proto], ["proto"])?;
    std::fs::write(out.join("urmotion_descriptor.bin"), prost::Message::encode_to_vec(&descriptors))?;
    tonic_prost_build::configure().build_client(true).build_server(true).compile_fds(descriptors)?;
    Ok(())
}

const WEB_SOURCES: [&str; 5] = ["index.html", "package.json", "package-lock.json", "vite.config.js", "src"];

fn build_web(out: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let web = Path::new("clients/web");
    for source in WEB_SOURCES {
        println!("cargo:rerun-if-changed={}", web.join(source).display());
    }
    println!("cargo:rerun-if-env-changed=URMOTION_SKIP_WEB");
    let dist = out.join("web-dist");
    let built = if std::env::var_os("URMOTION_SKIP_WEB").is_some() {
        Err("URMOTION_SKIP_WEB is set".to_owned())
    } else {
        npm_build(web, &out.join("web-src"), &dist)
    };
    let mut manifest = String::from(
        "/// The dashboard's files, by URL path.\npub static WEB_ASSETS: &[(&str, &[u8])] = &[\n",
    );
    let missing = match built {
        Ok(()) => {
            let mut files = Vec::new();
            collect(&dist, &mut files)?;
            files.sort();
            for file in files {
                let url = format!("/{}", file.strip_prefix(&dist)?.to_string_lossy().replace('\\', "/"));
                manifest
                    .push_str(&format!("    ({url:?}, include_bytes!({:?})),\n", file.display().to_string()));
            }
            None
        }
        Err(reason) => {
            println!("cargo:warning=the web dashboard was not built ({reason}); / will say how to build it");
            Some(reason)
        }
    };
    manifest.push_str(
        "];\n/// Why the dashboard is missing, when it is.\npub static WEB_MISSING: Option<&str> = ",
    );
    manifest.push_str(&match missing {
        Some(reason) => format!("Some({reason:?});\n"),
        None => "None;\n".to_owned(),
    });
    std::fs::write(out.join("web_assets.rs"), manifest)?;
    Ok(())
}

fn npm_build(web: &Path, work: &Path, dist: &Path) -> Result<(), String> {
    let npm = if cfg!(windows) { "npm.cmd" } else { "npm" };
    match Command::new(npm).arg("--version").output() {
        Ok(o) if o.status.success() => {}
        _ => return Err("npm is not installed; install Node.js 20 with npm and build again".into()),
    }
    std::fs::create_dir_all(work).map_err(|e| e.to_string())?;
    for source in WEB_SOURCES {
        copy(&web.join(source), &work.join(source)).map_err(|e| format!("copying {source}: {e}"))?;
    }
    // Reinstall only when the lock file changed since the last install.
    let stamp = work.join("node_modules").join(".urmotion-lock");
    let lock = std::fs::read(work.join("package-lock.json")).map_err(|e| e.to_string())?;
    if std::fs::read(&stamp).ok().as_deref() != Some(lock.as_slice()) {
        run(Command::new(npm).args(["ci", "--no-audit", "--no-fund", "--loglevel=error"]).current_dir(work))?;
        std::fs::write(&stamp, &lock).map_err(|e| e.to_string())?;
    }
    run(Command::new(npm).args(["run", "build", "--silent"]).env("URMOTION_WEB_OUT", dist).current_dir(work))
}

fn run(command: &mut Command) -> Result<(), String> {
    let output = command.output().map_err(|e| format!("{command:?}: {e}"))?;
    if output.status.success() {
        Ok(())
    } else {
        Err(format!("{command:?} failed: {}", String::from_utf8_lossy(&output.stderr).trim()))
    }
}

fn copy(from: &Path, to: &Path) -> std::io::Result<()> {
    if from.is_dir() {
        std::fs::create_dir_all(to)?;
        for entry in std::fs::read_dir(from)? {
            let entry = entry?;
            copy(&entry.path(), &to.join(entry.file_name()))?;
        }
        Ok(())
    } else {
        std::fs::copy(from, to).map(|_| ())
    }
}

fn collect(dir: &Path, files: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_dir() {
            collect(&path, files)?;
        } else {
            files.push(path);
        }
    }
    Ok(())
}
