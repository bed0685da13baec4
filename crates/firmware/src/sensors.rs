//! Drivers for the glider's sensors over embedded-hal 1.0's `I2c`, polled from the control loop
//! without waiting: the pressure sensor (TE's MS5837-30BA, Blue Robotics' Bar30, the usual depth
//! sensor of small AUVs) and the IMU (Bosch's BNO055, which fuses its own attitude).
//!
//! Written here rather than taken: the registry's `ms5837` and `bno055` crates block for each
//! conversion (18 ms for the pressure at its finest resolution) or are on embedded-hal 0.2; a
//! control loop of 1 ms must start a conversion, carry on, and read it when it is done.

use embedded_hal::i2c::I2c;

/// The MS5837's 7-bit address.
pub const MS5837_ADDRESS: u8 = 0x76;
const MS5837_RESET: u8 = 0x1E;
const MS5837_PROM_READ: u8 = 0xA0;
/// Pressure (D1) and temperature (D2) conversions at OSR 8192.
const MS5837_CONVERT_D1: u8 = 0x4A;
const MS5837_CONVERT_D2: u8 = 0x5A;
const MS5837_ADC_READ: u8 = 0x00;
/// A conversion at OSR 8192 takes 17.2 ms at most (datasheet); 20 leaves a margin.
const MS5837_CONVERSION_MS: u32 = 20;
const MS5837_RESET_MS: u32 = 10;

/// The MS5837's factory calibration (PROM words C1..C6).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Ms5837Calibration(pub [u16; 7]);

impl Ms5837Calibration {
    /// Pressure (Pa) and temperature (0.01 deg C) from the raw conversions, by the datasheet's
    /// first- and second-order compensation for the 30BA.
    pub fn compensate(&self, d1: u32, d2: u32) -> (f32, i32) {
        let c = |i: usize| i64::from(self.0[i]);
        let (d1, d2) = (i64::from(d1), i64::from(d2));
        let dt = d2 - c(5) * 256;
        let temp = 2000 + dt * c(6) / 8_388_608;
        let mut off = c(2) * 65_536 + c(4) * dt / 128;
        let mut sens = c(1) * 32_768 + c(3) * dt / 256;
        // Second order, as the datasheet gives it for the 30BA.
        let (ti, offi, sensi) = if temp < 2000 {
            let low = (temp - 2000) * (temp - 2000);
            let (mut offi, mut sensi) = (3 * low / 2, 5 * low / 8);
            if temp < -1500 {
                let very = (temp + 1500) * (temp + 1500);
                offi += 7 * very;
                sensi += 4 * very;
            }
            (3 * dt * dt / 8_589_934_592, offi, sensi)
        } else {
            (2 * dt * dt / 137_438_953_472, (temp - 2000) * (temp - 2000) / 16, 0)
        };
        off -= offi;
        sens -= sensi;
        // In 0.1 mbar (10 Pa).
        let p = (d1 * sens / 2_097_152 - off) / 8192;
        ((p * 10) as f32, (temp - ti) as i32)
    }

    /// Whether the words pass the PROM's CRC-4 (the datasheet's algorithm, over C0..C6).
    pub fn crc_ok(&self) -> bool {
        let mut words = [0u16; 8];
        words[..7].copy_from_slice(&self.0);
        let expected = words[0] >> 12;
        words[0] &= 0x0FFF;
        let mut rem: u16 = 0;
        for i in 0..16 {
            let word = words[i / 2];
            rem ^= if i % 2 == 1 { word & 0x00FF } else { word >> 8 };
            for _ in 0..8 {
                rem = if rem & 0x8000 != 0 { (rem << 1) ^ 0x3000 } else { rem << 1 };
            }
        }
        (rem >> 12) & 0xF == expected
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ms5837Step {
    /// Not initialised (or lost): reset at the next poll.
    Start,
    /// Reset at this time; the PROM is readable 10 ms later (the datasheet's 2.8 ms, and the
    /// margin Blue Robotics' library takes).
    Resetting { since_ms: u32 },
    /// Pressure converting since this time.
    Pressure { since_ms: u32 },
    /// Temperature converting since this time, with the pressure read.
    Temperature { since_ms: u32, d1: u32 },
}

/// The MS5837 pressure sensor, polled each tick: a pressure about every 40 ms.
pub struct Ms5837<I2C> {
    i2c: I2C,
    calibration: Option<Ms5837Calibration>,
    step: Ms5837Step,
    latest: Option<(f32, u32)>,
}

/// A pressure older than this is no reading (the sensor stopped answering), ms.
const STALE_MS: u32 = 500;

impl<I2C: I2c> Ms5837<I2C> {
    /// The sensor on `i2c`; it is reset and its calibration read at the first poll.
    pub fn new(i2c: I2C) -> Self {
        Ms5837 { i2c, calibration: None, step: Ms5837Step::Start, latest: None }
    }

    /// Moves the conversion on; any bus error starts over (the reading goes stale).
    pub fn poll(&mut self, now_ms: u32) {
        if self.advance(now_ms).is_err() {
            self.step = Ms5837Step::Start;
            self.calibration = None;
        }
    }

    fn advance(&mut self, now_ms: u32) -> Result<(), I2C::Error> {
        match self.step {
            Ms5837Step::Start => {
                self.i2c.write(MS5837_ADDRESS, &[MS5837_RESET])?;
                self.step = Ms5837Step::Resetting { since_ms: now_ms };
            }
            Ms5837Step::Resetting { since_ms } if now_ms.wrapping_sub(since_ms) >= MS5837_RESET_MS => {
                let mut words = [0u16; 7];
                for (i, word) in words.iter_mut().enumerate() {
                    let mut bytes = [0u8; 2];
                    self.i2c.write_read(MS5837_ADDRESS, &[MS5837_PROM_READ + 2 * i as u8], &mut bytes)?;
                    *word = u16::from_be_bytes(bytes);
                }
                let calibration = Ms5837Calibration(words);
                if calibration.crc_ok() {
                    self.calibration = Some(calibration);
                    self.i2c.write(MS5837_ADDRESS, &[MS5837_CONVERT_D1])?;
                    self.step = Ms5837Step::Pressure { since_ms: now_ms };
                } else {
                    self.step = Ms5837Step::Start;
                }
            }
            Ms5837Step::Pressure { since_ms } if now_ms.wrapping_sub(since_ms) >= MS5837_CONVERSION_MS => {
                let d1 = self.read_adc()?;
                self.i2c.write(MS5837_ADDRESS, &[MS5837_CONVERT_D2])?;
                self.step = Ms5837Step::Temperature { since_ms: now_ms, d1 };
            }
            Ms5837Step::Temperature { since_ms, d1 } if now_ms.wrapping_sub(since_ms) >= MS5837_CONVERSION_MS => {
                let d2 = self.read_adc()?;
                if let Some(calibration) = self.calibration {
                    self.latest = Some((calibration.compensate(d1, d2).0, now_ms));
                }
                self.i2c.write(MS5837_ADDRESS, &[MS5837_CONVERT_D1])?;
                self.step = Ms5837Step::Pressure { since_ms: now_ms };
            }
            _ => {}
        }
        Ok(())
    }

    fn read_adc(&mut self) -> Result<u32, I2C::Error> {
        let mut bytes = [0u8; 3];
        self.i2c.write_read(MS5837_ADDRESS, &[MS5837_ADC_READ], &mut bytes)?;
        Ok(u32::from_be_bytes([0, bytes[0], bytes[1], bytes[2]]))
    }

    /// The latest pressure (Pa), `None` if there is none from the last 500 ms.
    pub fn pressure_pa(&self, now_ms: u32) -> Option<f32> {
        self.latest.filter(|&(_, at)| now_ms.wrapping_sub(at) <= STALE_MS).map(|(pa, _)| pa)
    }
}

/// The BNO055's 7-bit address (ADR pin low).
pub const BNO055_ADDRESS: u8 = 0x28;
const BNO055_CHIP_ID: u8 = 0x00;
const BNO055_CHIP_ID_VALUE: u8 = 0xA0;
const BNO055_EULER: u8 = 0x1A;
const BNO055_OPR_MODE: u8 = 0x3D;
/// Nine-degrees-of-freedom fusion: absolute orientation from the accelerometer, gyroscope and
/// magnetometer.
const BNO055_MODE_NDOF: u8 = 0x0C;
/// Euler angles a 1/16 degree a count.
const BNO055_COUNTS_PER_DEG: f32 = 16.0;
/// Read the attitude at 50 Hz (the chip fuses at 100 Hz).
const BNO055_PERIOD_MS: u32 = 20;

/// The BNO055 IMU, polled each tick: its fused Euler angles every 20 ms.
pub struct Bno055<I2C> {
    i2c: I2C,
    ready: bool,
    last_read_ms: Option<u32>,
    latest: Option<([f32; 3], u32)>,
}

impl<I2C: I2c> Bno055<I2C> {
    /// The IMU on `i2c`; it is checked and put in NDOF fusion at the first poll.
    pub fn new(i2c: I2C) -> Self {
        Bno055 { i2c, ready: false, last_read_ms: None, latest: None }
    }

    /// Reads the attitude when due; a bus error or a wrong chip id starts over.
    pub fn poll(&mut self, now_ms: u32) {
        if self.last_read_ms.is_some_and(|last| now_ms.wrapping_sub(last) < BNO055_PERIOD_MS) {
            return;
        }
        self.last_read_ms = Some(now_ms);
        if self.advance(now_ms).is_err() {
            self.ready = false;
        }
    }

    fn advance(&mut self, now_ms: u32) -> Result<(), I2C::Error> {
        if !self.ready {
            let mut id = [0u8];
            self.i2c.write_read(BNO055_ADDRESS, &[BNO055_CHIP_ID], &mut id)?;
            if id[0] == BNO055_CHIP_ID_VALUE {
                // From config mode the switch takes 7 ms: the next read is 20 ms away.
                self.i2c.write(BNO055_ADDRESS, &[BNO055_OPR_MODE, BNO055_MODE_NDOF])?;
                self.ready = true;
            }
            return Ok(());
        }
        let mut bytes = [0u8; 6];
        self.i2c.write_read(BNO055_ADDRESS, &[BNO055_EULER], &mut bytes)?;
        let angle = |i: usize| f32::from(i16::from_le_bytes([bytes[i], bytes[i + 1]])) / BNO055_COUNTS_PER_DEG;
        // The chip gives heading, roll, pitch; mounted with its x axis forward and z up, its
        // pitch is positive nose down, the protocol's positive nose up.
        let (heading, roll, pitch) = (angle(0), angle(2), angle(4));
        self.latest = Some(([-pitch, roll, heading], now_ms));
        Ok(())
    }

    /// The latest pitch, roll and heading (deg), `None` if none from the last 500 ms.
    pub fn attitude(&self, now_ms: u32) -> Option<[f32; 3]> {
        self.latest.filter(|&(_, at)| now_ms.wrapping_sub(at) <= STALE_MS).map(|(a, _)| a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_hal::i2c::{ErrorKind, ErrorType, Operation};

    /// The datasheet's example calibration (MS5837-30BA, AN520), with its CRC nibble.
    fn example() -> Ms5837Calibration {
        let mut words = [0u16, 34982, 36352, 20328, 22354, 26646, 26146];
        for crc in 0..16u16 {
            words[0] = crc << 12;
            if Ms5837Calibration(words).crc_ok() {
                return Ms5837Calibration(words);
            }
        }
        unreachable!("one of the 16 nibbles is the CRC")
    }

    #[test]
    fn the_datasheet_example_compensates_to_its_figures() {
        let (pa, temp) = example().compensate(4_958_179, 6_815_414);
        // The datasheet: 19.81 deg C and 3999.8 mbar (its TEMP is 1981.4, rounded down; the
        // integer arithmetic it prescribes truncates towards zero, to 1982); the second order
        // takes off under 0.1 deg C here.
        assert!((1981..=1982).contains(&temp), "{temp}");
        assert!((399_900.0..=400_000.0).contains(&pa), "{pa} Pa");
        let mut words = example().0;
        words[3] ^= 1;
        assert!(!Ms5837Calibration(words).crc_ok(), "a flipped bit fails the CRC");
    }

    /// A bus with an MS5837 and a BNO055 on it, answering from the example's values.
    #[derive(Default)]
    struct Bus {
        command: Option<u8>,
        fail: bool,
        writes: Vec<(u8, Vec<u8>)>,
        /// The test's clock, for the reset time.
        now_ms: u32,
        reset_at_ms: Option<u32>,
    }

    impl ErrorType for Bus {
        type Error = ErrorKind;
    }

    impl I2c for Bus {
        fn transaction(&mut self, address: u8, operations: &mut [Operation<'_>]) -> Result<(), ErrorKind> {
            if self.fail {
                return Err(ErrorKind::Other);
            }
            for op in operations {
                match op {
                    Operation::Write(bytes) => {
                        self.writes.push((address, bytes.to_vec()));
                        if address == MS5837_ADDRESS && bytes[0] == MS5837_RESET {
                            self.reset_at_ms = Some(self.now_ms);
                        }
                        let resetting = self.reset_at_ms.is_some_and(|at| self.now_ms - at < 3);
                        if address == MS5837_ADDRESS && bytes[0] >= MS5837_PROM_READ && resetting {
                            return Err(ErrorKind::Other); // the chip NACKs while it resets
                        }
                        if address == MS5837_ADDRESS && matches!(bytes[0], MS5837_CONVERT_D1 | MS5837_CONVERT_D2) {
                            self.command = Some(bytes[0]);
                        }
                        if address == MS5837_ADDRESS && bytes[0] >= MS5837_PROM_READ {
                            self.command = Some(bytes[0]);
                        }
                        if address == BNO055_ADDRESS {
                            self.command = Some(bytes[0]);
                        }
                    }
                    Operation::Read(buf) => {
                        let answer: Vec<u8> = match (address, self.command) {
                            (MS5837_ADDRESS, Some(c)) if c >= MS5837_PROM_READ => {
                                example().0[usize::from((c - MS5837_PROM_READ) / 2)].to_be_bytes().to_vec()
                            }
                            (MS5837_ADDRESS, Some(MS5837_CONVERT_D1)) => 4_958_179u32.to_be_bytes()[1..].to_vec(),
                            (MS5837_ADDRESS, Some(MS5837_CONVERT_D2)) => 6_815_414u32.to_be_bytes()[1..].to_vec(),
                            (BNO055_ADDRESS, Some(BNO055_CHIP_ID)) => vec![BNO055_CHIP_ID_VALUE],
                            // Heading 90, roll -5, pitch 10 deg (nose down, to the chip).
                            (BNO055_ADDRESS, Some(BNO055_EULER)) => {
                                [1440i16, -80, 160].iter().flat_map(|v| v.to_le_bytes()).collect()
                            }
                            _ => vec![0; buf.len()],
                        };
                        buf.copy_from_slice(&answer[..buf.len()]);
                    }
                }
            }
            Ok(())
        }
    }

    #[test]
    fn the_pressure_sensor_converts_without_waiting_and_goes_stale_when_it_stops() {
        let mut sensor = Ms5837::new(Bus::default());
        let poll = |sensor: &mut Ms5837<Bus>, now: u32| {
            sensor.i2c.now_ms = now;
            sensor.poll(now);
        };
        for now in 0..50 {
            poll(&mut sensor, now);
            assert_eq!(sensor.pressure_pa(now), None, "nothing before the reset and both conversions, at {now} ms");
        }
        poll(&mut sensor, 50);
        let pa = sensor.pressure_pa(50).expect("a pressure 10 + 20 + 20 ms after the start");
        assert!((399_900.0..=400_000.0).contains(&pa));
        sensor.i2c.fail = true;
        for now in 51..600 {
            poll(&mut sensor, now);
        }
        assert_eq!(sensor.pressure_pa(600), None, "stale after 500 ms without a reading");
        sensor.i2c.fail = false;
        for now in 600..700 {
            poll(&mut sensor, now);
        }
        assert!(sensor.pressure_pa(700).is_some(), "it starts over after the bus came back");
    }

    #[test]
    fn the_imu_reads_its_fused_angles_at_50_hz_in_the_protocols_signs() {
        let mut imu = Bno055::new(Bus::default());
        imu.poll(0);
        assert!(imu.i2c.writes.contains(&(BNO055_ADDRESS, vec![BNO055_OPR_MODE, BNO055_MODE_NDOF])));
        imu.poll(10);
        assert_eq!(imu.attitude(10), None, "not read again within 20 ms");
        imu.poll(20);
        assert_eq!(imu.attitude(20), Some([-10.0, -5.0, 90.0]), "pitch nose up positive, roll, heading");
    }
}
