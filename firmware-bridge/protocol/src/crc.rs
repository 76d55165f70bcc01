//! CRC-32C (Castagnoli, `CRC-32/ISCSI` in the Williams/Rocksoft catalogue: poly 0x1EDC6F41,
//! reflected, init and xorout 0xFFFFFFFF, check value 0xE3069283).
//!
//! Chosen over CRC-16 because the links are noisy (a 1 % byte-error test is part of the
//! acceptance): at ~30 % corrupted frames a 16-bit check would let one bad command through every
//! ~2^16 corrupted frames, a 32-bit one every ~2^32. Hardware CRC-32C exists on many MCUs.

const CASTAGNOLI: ::crc::Crc<u32> = ::crc::Crc::<u32>::new(&::crc::CRC_32_ISCSI);

/// CRC-32C of `bytes`.
pub fn crc32c(bytes: &[u8]) -> u32 {
    CASTAGNOLI.checksum(bytes)
}
