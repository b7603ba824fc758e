//! The machine `gyrocomp bench` runs on, and the kernel's limit there: the CPU's vendor,
//! family and model (CPUID), the vector width its floating-point pipes execute, the cores,
//! a measured clock, and from those and the kernel's counted operations
//! ([`gyrocomp::objective::opcount`]) the fewest nanoseconds a sample and candidate can take.
//!
//! The limit is a throughput bound: every arithmetic operation needs a slot on a pipe that
//! executes it, nothing else stalls. On Intel the FMA ports execute adds, multiplies and
//! FMAs alike (two ports assumed); AMD's Zen cores have two FMA/multiply pipes and two add
//! pipes. A vector wider than the datapath (AVX2 on Zen 1's 128-bit pipes, AVX-512 on Zen
//! 4's 256-bit ones) takes one slot per datapath-wide half. Divisions and square roots
//! are counted as one FMA-pipe slot, which makes the bound a lower one.

use gyrocomp::objective::opcount::OpCounts;
use serde::Serialize;
use std::time::Instant;

/// What the CPU is and how wide it computes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Machine {
    /// CPUID vendor, e.g. `AuthenticAMD`.
    pub vendor: String,
    /// CPUID brand string, e.g. `AMD EPYC 7551 32-Core Processor`.
    pub brand: String,
    /// CPUID family (base + extended).
    pub family: u32,
    /// CPUID model (with the extended model).
    pub model: u32,
    /// The microarchitecture as far as the table knows it (`unknown` otherwise).
    pub microarchitecture: String,
    /// Cores the process may use (`available_parallelism`).
    pub cores: usize,
    /// Clock measured by a chain of dependent integer operations (one per cycle), GHz.
    pub clock_ghz: f64,
    /// The kernel's instruction set here.
    pub instruction_set: &'static str,
    /// Bits per vector of that instruction set.
    pub vector_bits: u32,
    /// Bits the floating-point pipes execute per slot (the datapath).
    pub datapath_bits: u32,
    /// Pipes that execute FMAs and multiplies.
    pub fma_pipes: u32,
    /// Pipes that execute only adds (0 where the FMA pipes take them, as on Intel).
    pub add_pipes: u32,
}

impl Machine {
    /// The machine this process runs on (CPUID on x86-64; `unknown` elsewhere).
    pub fn detect(instruction_set: &'static str) -> Self {
        let (vendor, brand, family, model) = cpuid();
        let vector_bits = match instruction_set {
            "avx512" => 512,
            "avx2+fma" => 256,
            _ => 128,
        };
        let (arch, datapath_bits, fma_pipes, add_pipes) = uarch(&vendor, family, model);
        Machine {
            vendor,
            brand,
            family,
            model,
            microarchitecture: arch.to_string(),
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            clock_ghz: measure_clock_ghz(),
            instruction_set,
            vector_bits,
            datapath_bits: datapath_bits.min(vector_bits),
            fma_pipes,
            add_pipes,
        }
    }

    /// `"256-bit AVX2 executed as 2 x 128-bit"` or `"256-bit AVX2 at full width"`.
    pub fn width_in_words(&self) -> String {
        let isa = match self.instruction_set {
            "avx512" => "AVX-512",
            "avx2+fma" => "AVX2",
            _ => "portable code",
        };
        if self.datapath_bits < self.vector_bits {
            format!(
                "{}-bit {isa} executed as {} x {}-bit",
                self.vector_bits,
                self.vector_bits / self.datapath_bits,
                self.datapath_bits
            )
        } else {
            format!("{}-bit {isa} at full width", self.vector_bits)
        }
    }

    /// The fewest cycles one core needs for `ops`, one candidate's operations per sample:
    /// the busiest pipe class's slots (module docs).
    pub fn cycles_per_sample(&self, ops: &OpCounts) -> f64 {
        let lanes = f64::from(self.datapath_bits) / 64.0;
        let fma = f64::from(self.fma_pipes) * lanes;
        if self.add_pipes == 0 {
            return ops.arithmetic() / fma;
        }
        let add = f64::from(self.add_pipes) * lanes;
        let multiplies = (ops.fma + ops.mul + ops.div_sqrt) / fma;
        let adds = ops.add / add;
        let all = ops.arithmetic() / (fma + add);
        multiplies.max(adds).max(all)
    }

    /// The limit in ns per sample per candidate with `threads` worker threads (at most
    /// one per core).
    pub fn limit_ns(&self, ops: &OpCounts, threads: usize) -> f64 {
        let cores = threads.clamp(1, self.cores.max(1)) as f64;
        self.cycles_per_sample(ops) / (self.clock_ghz * cores)
    }
}

/// The pipes of a known microarchitecture: (name, datapath bits, FMA pipes, add-only
/// pipes). Intel's two FMA ports take adds too; a Xeon with one AVX-512 FMA unit would
/// halve its AVX-512 numbers (not told by CPUID).
fn uarch(vendor: &str, family: u32, model: u32) -> (&'static str, u32, u32, u32) {
    match (vendor, family) {
        ("AuthenticAMD" | "HygonGenuine", 0x17) if model < 0x30 => ("Zen / Zen+", 128, 2, 2),
        ("AuthenticAMD", 0x17) => ("Zen 2", 256, 2, 2),
        ("AuthenticAMD", 0x19) if matches!(model, 0x10..=0x1f | 0x60..=0x7f | 0xa0..=0xaf) => {
            ("Zen 4", 256, 2, 2)
        }
        ("AuthenticAMD", 0x19) => ("Zen 3", 256, 2, 2),
        ("AuthenticAMD", 0x1a) => ("Zen 5", 512, 2, 2),
        ("GenuineIntel", 6) => ("Intel core (two FMA ports assumed)", 512, 2, 0),
        _ => ("unknown (two FMA ports assumed)", 512, 2, 0),
    }
}

#[cfg(target_arch = "x86_64")]
fn cpuid() -> (String, String, u32, u32) {
    use std::arch::x86_64::__cpuid;
    // (safe since Rust 1.87: CPUID exists on every x86-64 CPU)
    let v = __cpuid(0);
    let bytes: Vec<u8> = [v.ebx, v.edx, v.ecx]
        .iter()
        .flat_map(|r| r.to_le_bytes())
        .collect();
    let vendor = String::from_utf8_lossy(&bytes).trim().to_string();
    let l1 = __cpuid(1);
    let base_family = (l1.eax >> 8) & 0xf;
    let base_model = (l1.eax >> 4) & 0xf;
    let family = if base_family == 0xf {
        base_family + ((l1.eax >> 20) & 0xff)
    } else {
        base_family
    };
    let model = if base_family == 0xf || base_family == 6 {
        (((l1.eax >> 16) & 0xf) << 4) | base_model
    } else {
        base_model
    };
    let ext = __cpuid(0x8000_0000).eax;
    let brand = if ext >= 0x8000_0004 {
        let b: Vec<u8> = (0x8000_0002u32..=0x8000_0004)
            .flat_map(|leaf| {
                // the leaf is at most the highest extended leaf (checked above)
                let r = __cpuid(leaf);
                [r.eax, r.ebx, r.ecx, r.edx]
                    .into_iter()
                    .flat_map(|x| x.to_le_bytes())
            })
            .collect();
        String::from_utf8_lossy(&b)
            .trim_matches(char::from(0))
            .trim()
            .to_string()
    } else {
        String::new()
    };
    (vendor, brand, family, model)
}

#[cfg(not(target_arch = "x86_64"))]
fn cpuid() -> (String, String, u32, u32) {
    ("unknown".into(), String::new(), 0, 0)
}

/// The clock from a chain of dependent integer add-xor pairs (one cycle each on every
/// x86-64 core since 2006): cycles over seconds, the best of 5 runs of 20 ms or so.
fn measure_clock_ghz() -> f64 {
    const STEPS: u64 = 20_000_000;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let (a, b) = (
            std::hint::black_box(0x9e37_79b9u64),
            std::hint::black_box(7u64),
        );
        let mut x = std::hint::black_box(1u64);
        let start = Instant::now();
        for _ in 0..STEPS {
            x = x.wrapping_add(a) ^ b;
        }
        std::hint::black_box(x);
        best = best.min(start.elapsed().as_secs_f64());
    }
    // two operations (two cycles) per step
    2.0 * STEPS as f64 / best / 1e9
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zen1() -> Machine {
        Machine {
            vendor: "AuthenticAMD".into(),
            brand: String::new(),
            family: 0x17,
            model: 1,
            microarchitecture: "Zen / Zen+".into(),
            cores: 2,
            clock_ghz: 2.0,
            instruction_set: "avx2+fma",
            vector_bits: 256,
            datapath_bits: 128,
            fma_pipes: 2,
            add_pipes: 2,
        }
    }

    /// The bound by hand: 40 FMAs and 8 adds on Zen 1 (two 2-lane FMA pipes, two 2-lane
    /// add pipes): the FMA pipes need 10 cycles, the add pipes 2; at 2 GHz on 2 cores,
    /// 2.5 ns. On an Intel core with two 8-lane FMA ports that take the adds: 48/16 = 3
    /// cycles.
    #[test]
    fn the_limit_is_the_busiest_pipes_slots() {
        let ops = OpCounts {
            fma: 40.0,
            add: 8.0,
            ..Default::default()
        };
        let m = zen1();
        assert_eq!(m.cycles_per_sample(&ops), 10.0);
        assert!((m.limit_ns(&ops, 2) - 2.5).abs() < 1e-12);
        assert!(
            (m.limit_ns(&ops, 8) - 2.5).abs() < 1e-12,
            "threads beyond cores"
        );
        assert_eq!(m.width_in_words(), "256-bit AVX2 executed as 2 x 128-bit");
        let intel = Machine {
            vendor: "GenuineIntel".into(),
            family: 6,
            microarchitecture: "Intel".into(),
            instruction_set: "avx512",
            vector_bits: 512,
            datapath_bits: 512,
            add_pipes: 0,
            ..zen1()
        };
        assert_eq!(intel.cycles_per_sample(&ops), 3.0);
        assert_eq!(intel.width_in_words(), "512-bit AVX-512 at full width");
    }

    /// The table: this project's machines (Zen 1 family 23 model 1, Zen 3 family 25
    /// model 1, an AVX-512 Xeon) and the detection on this one (a clock of a plausible
    /// size, at least one core).
    #[test]
    fn known_machines_and_this_one() {
        assert_eq!(uarch("AuthenticAMD", 0x17, 1).1, 128);
        assert_eq!(uarch("AuthenticAMD", 0x19, 1).0, "Zen 3");
        assert_eq!(uarch("AuthenticAMD", 0x19, 0x11).0, "Zen 4");
        assert_eq!(uarch("GenuineIntel", 6, 0x55).3, 0);
        let m = Machine::detect(gyrocomp::objective::kernel::instruction_set());
        assert!(m.cores >= 1);
        // (a debug build or a loaded machine reads low: only the order of magnitude)
        assert!(m.clock_ghz > 0.05 && m.clock_ghz < 8.0, "{}", m.clock_ghz);
    }
}
