//! Resident memory of a process, from `/proc/<pid>/status`, split the way a leak shows.
//!
//! `VmRSS` is the sum of three parts that mean different things for a long-running stack:
//!
//! - `RssAnon`: private anonymous pages — heap, thread stacks, private buffers. A leak (a
//!   collection that grows per episode, an unfreed allocation) shows here and only here.
//! - `RssShmem`: pages of shared memory this process has touched — iceoryx2's segments under
//!   `/dev/shm`. They are sized once when a service is created and touched lazily (the
//!   trajectory service's data segment is 8 chunks of 30 000 samples, 53.8 MB, and a chunk's
//!   pages become resident the first time a plan is written to it), so this part rises towards
//!   the size of the mapped segments as more chunks are used, and is bounded by it.
//! - `RssFile`: file-backed pages (the binary, shared libraries), which the kernel may drop and
//!   re-read under memory pressure.

use std::path::Path;

/// One sample of a process's resident memory (KiB, as the kernel reports it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Rss {
    /// `VmRSS`: all resident pages.
    pub total_kib: u64,
    /// `RssAnon`: private anonymous pages (heap, stacks).
    pub anon_kib: u64,
    /// `RssFile`: file-backed pages.
    pub file_kib: u64,
    /// `RssShmem`: shared-memory pages touched.
    pub shmem_kib: u64,
}

impl Rss {
    /// Parses the text of `/proc/<pid>/status`.
    pub fn parse(status: &str) -> Result<Rss, String> {
        let field = |name: &str| -> Result<u64, String> {
            let line = status
                .lines()
                .find_map(|l| l.strip_prefix(name)?.strip_prefix(':'))
                .ok_or_else(|| format!("no {name} line"))?;
            let value = line.trim();
            let number = value
                .strip_suffix("kB")
                .ok_or_else(|| format!("{name}: {value:?} is not in kB"))?;
            number
                .trim()
                .parse()
                .map_err(|_| format!("{name}: {value:?} is not a number of kB"))
        };
        Ok(Rss {
            total_kib: field("VmRSS")?,
            anon_kib: field("RssAnon")?,
            file_kib: field("RssFile")?,
            shmem_kib: field("RssShmem")?,
        })
    }

    /// Reads `/proc/<pid>/status`.
    pub fn of_pid(pid: u32) -> Result<Rss, String> {
        let path = format!("/proc/{pid}/status");
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
        Rss::parse(&text).map_err(|e| format!("{path}: {e}"))
    }
}

/// The shared memory of an iceoryx2 domain: the apparent size of its files under `/dev/shm`
/// (what the segments were created with, the bound on any process's `RssShmem`) and what the
/// tmpfs has actually allocated for them (the pages written so far), in KiB.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DomainShm {
    /// Files.
    pub files: usize,
    /// Sum of the files' sizes.
    pub apparent_kib: u64,
    /// Sum of the blocks allocated to them.
    pub allocated_kib: u64,
}

impl DomainShm {
    /// Measures the domain `prefix` under `dir` (`/dev/shm`).
    pub fn measure(dir: &Path, prefix: &str) -> Result<DomainShm, String> {
        use std::os::unix::fs::MetadataExt;
        let mut out = DomainShm::default();
        let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for e in entries.flatten() {
            if !e.file_name().to_string_lossy().starts_with(prefix) {
                continue;
            }
            // A file removed between listing and stat is a service going away: skip it.
            let Ok(m) = e.metadata() else { continue };
            out.files += 1;
            out.apparent_kib += m.len().div_ceil(1024);
            out.allocated_kib += m.blocks() * 512 / 1024;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STATUS: &str = "Name:\tbilbo-control\nVmPeak:\t  900000 kB\nVmHWM:\t   41000 kB\n\
        VmRSS:\t   40000 kB\nRssAnon:\t   12000 kB\nRssFile:\t   20000 kB\nRssShmem:\t    8000 kB\n\
        Threads:\t5\n";

    #[test]
    fn the_three_parts_are_read() {
        assert_eq!(
            Rss::parse(STATUS),
            Ok(Rss {
                total_kib: 40_000,
                anon_kib: 12_000,
                file_kib: 20_000,
                shmem_kib: 8_000,
            })
        );
    }

    #[test]
    fn a_missing_or_malformed_line_is_named() {
        let e = Rss::parse("Name:\tx\nVmRSS:\t 1 kB\n").unwrap_err();
        assert!(e.contains("no RssAnon line"), "{e}");
        let e = Rss::parse(&STATUS.replace("12000 kB", "12000 MB")).unwrap_err();
        assert!(e.contains("RssAnon") && e.contains("not in kB"), "{e}");
        let e = Rss::parse(&STATUS.replace("12000 kB", "x kB")).unwrap_err();
        assert!(e.contains("not a number"), "{e}");
    }

    #[test]
    fn this_process_has_resident_memory() {
        let me = Rss::of_pid(std::process::id()).unwrap();
        assert!(me.total_kib > 0 && me.anon_kib > 0, "{me:?}");
        assert!(Rss::of_pid(u32::MAX).is_err());
    }

    #[test]
    fn domain_shm_counts_only_the_prefix() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("dom_a"), vec![1u8; 10_000]).unwrap();
        std::fs::write(dir.path().join("other"), vec![1u8; 10_000]).unwrap();
        let f = std::fs::File::create(dir.path().join("dom_sparse")).unwrap();
        f.set_len(1 << 20).unwrap();
        let m = DomainShm::measure(dir.path(), "dom_").unwrap();
        assert_eq!(m.files, 2);
        assert_eq!(m.apparent_kib, 10 + 1024);
        // The sparse file has no blocks; the written one has at least its 10 000 bytes.
        assert!(m.allocated_kib >= 10 && m.allocated_kib < 100, "{m:?}");
    }
}
