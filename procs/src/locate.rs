//! Where an executable of ours is: next to the running program (a cargo
//! build: `target/debug`, `target/release`), else where `ros2 run pkg exe`
//! looks in a colcon install, `<prefix>/lib/<pkg>/<exe>` for each prefix of
//! `AMENT_PREFIX_PATH` (first wins). See docs/colcon.md.

use std::{
    ffi::OsStr,
    path::{Path, PathBuf},
};

use multirotor_ros::BoxError;

/// The executable `exe` of the ROS 2 package `pkg`: `bin_dir/exe` if it is
/// there, else the first `<prefix>/lib/<pkg>/<exe>` of `ament_prefix_path`.
pub fn locate(
    bin_dir: &Path,
    pkg: &str,
    exe: &str,
    ament_prefix_path: Option<&OsStr>,
) -> Option<PathBuf> {
    let beside = bin_dir.join(exe);
    if beside.is_file() {
        return Some(beside);
    }
    std::env::split_paths(ament_prefix_path?)
        .filter(|prefix| !prefix.as_os_str().is_empty())
        .map(|prefix| prefix.join("lib").join(pkg).join(exe))
        .find(|path| path.is_file())
}

/// [`locate`] for each `(package, executable)` of `needed`, from the folder
/// of the running program and this process's `AMENT_PREFIX_PATH`; an error
/// naming the first one found nowhere and `build_hint` (how to build it).
pub fn executables(needed: &[(&str, &str)], build_hint: &str) -> Result<Vec<PathBuf>, BoxError> {
    let exe = std::env::current_exe()?;
    let bin_dir = exe
        .parent()
        .ok_or("cannot find the folder of this executable")?
        .to_path_buf();
    let prefixes = std::env::var_os("AMENT_PREFIX_PATH");
    needed
        .iter()
        .map(|(pkg, name)| {
            locate(&bin_dir, pkg, name, prefixes.as_deref()).ok_or_else(|| {
                format!(
                    "{name} is neither next to this program ({}) nor in lib/{pkg}/ of a prefix of \
                     AMENT_PREFIX_PATH: build it first ({build_hint}, or colcon build and source \
                     install/setup.bash)",
                    bin_dir.display()
                )
                .into()
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::locate;
    use std::{ffi::OsString, fs, path::PathBuf};

    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "multirotor_procs_locate_{tag}_{}",
            std::process::id()
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn touch(path: &std::path::Path) {
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(path, b"").unwrap();
    }

    #[test]
    fn beside_the_launcher_first_then_the_ament_prefixes_in_order() {
        let root = scratch("order");
        let bin_dir = root.join("target/debug");
        fs::create_dir_all(&bin_dir).unwrap();
        let (first, second) = (root.join("install/a"), root.join("install/b"));
        touch(&second.join("lib/plant_node/plant_node"));
        let path =
            std::env::join_paths([root.join("missing"), first.clone(), second.clone()]).unwrap();
        // only the second prefix has it
        assert_eq!(
            locate(&bin_dir, "plant_node", "plant_node", Some(&path)),
            Some(second.join("lib/plant_node/plant_node"))
        );
        // the first prefix wins once it has it too
        touch(&first.join("lib/plant_node/plant_node"));
        assert_eq!(
            locate(&bin_dir, "plant_node", "plant_node", Some(&path)),
            Some(first.join("lib/plant_node/plant_node"))
        );
        // and a binary next to the launcher wins over every prefix
        touch(&bin_dir.join("plant_node"));
        assert_eq!(
            locate(&bin_dir, "plant_node", "plant_node", Some(&path)),
            Some(bin_dir.join("plant_node"))
        );
        // the package folder is the package's, not the executable's
        touch(&second.join("lib/multirotor_bag/bag"));
        assert_eq!(
            locate(&bin_dir, "multirotor_bag", "bag", Some(&path)),
            Some(second.join("lib/multirotor_bag/bag"))
        );
        assert_eq!(locate(&bin_dir, "bag", "bag", Some(&path)), None);
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn nothing_found_without_a_prefix_path_or_with_an_empty_one() {
        let root = scratch("none");
        let bin_dir = root.join("target/debug");
        fs::create_dir_all(&bin_dir).unwrap();
        assert_eq!(locate(&bin_dir, "plant_node", "plant_node", None), None);
        let empty = OsString::new();
        assert_eq!(
            locate(&bin_dir, "plant_node", "plant_node", Some(&empty)),
            None
        );
        fs::remove_dir_all(&root).unwrap();
    }
}
