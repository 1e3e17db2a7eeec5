//! `--device auto|cpu|cuda[:N]`, parsed once and shared by every command that runs a model.
use std::{fmt, str::FromStr};

/// Where a model runs. `Auto` picks the first CUDA device when libtorch sees one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DeviceSpec {
    /// The first CUDA device when libtorch sees one, else the CPU.
    #[default]
    Auto,
    /// The CPU.
    Cpu,
    /// CUDA device N.
    Cuda(usize),
}

impl DeviceSpec {
    /// The tch device this spec names; `cuda:N` fails when that GPU is not there.
    pub fn resolve(self) -> anyhow::Result<tch::Device> {
        match self {
            DeviceSpec::Auto => Ok(tch::Device::cuda_if_available()),
            DeviceSpec::Cpu => Ok(tch::Device::Cpu),
            DeviceSpec::Cuda(n) => {
                let count = tch::Cuda::device_count() as usize;
                anyhow::ensure!(
                    n < count,
                    "device cuda:{n} requested but libtorch sees {count} CUDA device(s) \
                     (a CPU-only libtorch or no GPU); use --device cpu or auto"
                );
                Ok(tch::Device::Cuda(n))
            }
        }
    }
}

impl FromStr for DeviceSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(DeviceSpec::Auto),
            "cpu" => Ok(DeviceSpec::Cpu),
            "cuda" | "gpu" => Ok(DeviceSpec::Cuda(0)),
            other => match other.strip_prefix("cuda:").map(str::parse::<usize>) {
                Some(Ok(n)) => Ok(DeviceSpec::Cuda(n)),
                _ => Err(format!(
                    "bad device {s:?}: expected auto, cpu, cuda or cuda:N"
                )),
            },
        }
    }
}

impl fmt::Display for DeviceSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DeviceSpec::Auto => write!(f, "auto"),
            DeviceSpec::Cpu => write!(f, "cpu"),
            DeviceSpec::Cuda(n) => write!(f, "cuda:{n}"),
        }
    }
}

/// Sets libtorch's CPU intra-op threads; `0` keeps libtorch's default (one per core).
///
/// The CLI defaults to 1: libtorch's OpenMP workers spin-wait between ops, so on a small shared
/// CPU the default made the `small` MDM's 50-step sampling 20x slower (10-30 s instead of 0.55 s
/// with 1 thread on the oversubscribed 2-core box; docs/benchmarks-mdm.md).
pub fn set_cpu_threads(n: usize) {
    if n > 0 {
        tch::set_num_threads(n as i32);
    }
}

/// Human-readable name of a resolved device, for logs and diagnostics.
pub fn describe(device: tch::Device) -> String {
    match device {
        tch::Device::Cpu => format!("cpu ({} threads)", tch::get_num_threads()),
        tch::Device::Cuda(n) => format!("cuda:{n}"),
        other => format!("{other:?}"),
    }
}

/// Keeps freed CPU tensor memory in the process (glibc `mallopt`): every buffer below 32 MiB
/// comes from the heap instead of its own `mmap`, and freed memory is not handed back to the
/// kernel until 512 MiB are free. A training step allocates and frees thousands of
/// megabyte-sized tensors; with glibc's defaults each one is fresh pages (page faults), and with
/// several worker threads those faults serialise on the process's address-space lock: two
/// `pretrain --workers 2` threads ran at 0.21 s per `small` step, at 0.15 s with this
/// (docs/benchmarks-mdm.md). No-op off glibc.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // glibc malloc.h parameter numbers.
        const M_TRIM_THRESHOLD: i32 = -1;
        const M_TOP_PAD: i32 = -2;
        const M_MMAP_THRESHOLD: i32 = -3;
        extern "C" {
            fn mallopt(param: i32, value: i32) -> i32;
        }
        // SAFETY: mallopt only changes allocator tunables; called before the worker threads start.
        unsafe {
            mallopt(M_MMAP_THRESHOLD, 32 << 20);
            mallopt(M_TRIM_THRESHOLD, 512 << 20);
            mallopt(M_TOP_PAD, 64 << 20);
        }
    }
}

/// The CPU kernel caps of a training run, as libtorch's ATen and oneDNN name them: AVX2 at most.
pub const TRAINING_KERNEL_CAPS: [(&str, &str); 2] = [
    ("ATEN_CPU_CAPABILITY", "avx2"),
    ("ONEDNN_MAX_CPU_ISA", "AVX2"),
];

/// Each `(variable, value)` of [`TRAINING_KERNEL_CAPS`] as it will be in effect given the
/// process's environment `get`: the user's own value where set, the cap otherwise.
fn kernel_caps(get: impl Fn(&str) -> Option<String>) -> Vec<(&'static str, String)> {
    TRAINING_KERNEL_CAPS
        .iter()
        .map(|&(var, cap)| (var, get(var).unwrap_or_else(|| cap.to_owned())))
        .collect()
}

/// Caps libtorch's and oneDNN's CPU kernels at AVX2 for this process, each unless the user set
/// its variable; returns the settings in effect (`VAR=value ...`) for the run's log.
///
/// Where the CPU has AVX-512 both libraries pick it, and its sums round differently from the
/// AVX2 ones: a training run drifted in the 7th digit from its first steps from the same run on
/// an AVX2 CPU. Capped, an AVX-512 AMD EPYC gives the AVX2 run's losses at all 17 digits
/// (models/README.md "Training"); on an AVX2 CPU the caps change nothing. Both libraries read
/// their variable once, at their first kernel: call this first, while the process has one thread.
pub fn cap_cpu_kernels_for_training() -> String {
    let caps = kernel_caps(|var| std::env::var_os(var).map(|v| v.to_string_lossy().into_owned()));
    for (var, value) in &caps {
        if std::env::var_os(var).is_none() {
            std::env::set_var(var, value);
        }
    }
    caps.iter()
        .map(|(var, value)| format!("{var}={value}"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_device_specs() {
        assert_eq!("auto".parse::<DeviceSpec>().unwrap(), DeviceSpec::Auto);
        assert_eq!("CPU".parse::<DeviceSpec>().unwrap(), DeviceSpec::Cpu);
        assert_eq!("cuda".parse::<DeviceSpec>().unwrap(), DeviceSpec::Cuda(0));
        assert_eq!("cuda:3".parse::<DeviceSpec>().unwrap(), DeviceSpec::Cuda(3));
        assert!("cuda:x".parse::<DeviceSpec>().is_err());
        assert!("tpu".parse::<DeviceSpec>().is_err());
        assert_eq!(DeviceSpec::Cuda(1).to_string(), "cuda:1");
    }

    #[test]
    fn cpu_resolves_and_missing_gpu_is_a_clear_error() {
        assert_eq!(DeviceSpec::Cpu.resolve().unwrap(), tch::Device::Cpu);
        let n = tch::Cuda::device_count() as usize;
        let err = DeviceSpec::Cuda(n).resolve().unwrap_err().to_string();
        assert!(err.contains("requested"), "{err}");
    }

    #[test]
    fn kernel_caps_keep_what_the_user_set() {
        let caps = kernel_caps(|_| None);
        assert_eq!(
            caps,
            [
                ("ATEN_CPU_CAPABILITY", "avx2".to_owned()),
                ("ONEDNN_MAX_CPU_ISA", "AVX2".to_owned())
            ]
        );
        let caps = kernel_caps(|var| (var == "ATEN_CPU_CAPABILITY").then(|| "avx512".to_owned()));
        assert_eq!(caps[0].1, "avx512");
        assert_eq!(caps[1].1, "AVX2");
    }
}
