//! The glider firmware on the Teensy 4.1 (NXP i.MX RT1062, a 600 MHz Cortex-M7), on
//! `teensy4-bsp`: the glider's USB serial port (CDC ACM, what the Web Serial panel and
//! `glidewright link` open), the two step/dir stepper drivers with their home switches, the
//! roll servo on FlexPWM, SysTick as the millisecond clock, and the i.MX's WDOG1 watchdog fed
//! after every tick. Pins and wiring: the README, "Firmware".
//!
//! The pressure sensor (MS5837-30BA) and the IMU (BNO055) are on I2C, read by the firmware
//! core's polled drivers (`glidewright_firmware::sensors`). **Not on this board yet:** the
//! battery monitor (telemetry says NaN and `battery_min_v` cannot abort). The parameter store is
//! a sector of the flash, written through the boot ROM's driver ([`FlashStore`]). Without a
//! depth reading a dive aborts at once: the firmware never dives blind.
//!
//! Written here rather than taken: the servo's PWM (imxrt-hal's FlexPWM driver implements no
//! embedded-hal PWM trait, by design), the USB serial port's embedded-io adapter, and the three
//! watchdog register writes.
#![no_std]
#![no_main]

use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicU32, Ordering};

use alloc::vec::Vec;
use bsp::hal::lpi2c::Lpi2c;
use cortex_m::peripheral::syst::SystClkSource;
use embedded_alloc::LlffHeap as Heap;
use glidewright_firmware::sensors::{Bno055, Ms5837};
use glidewright_firmware::{Firmware, Hardware, ParamStore, Readings, Sensors, StepDir, PAPER_GLIDER};

use teensy4_bsp as bsp;
use teensy4_panic as _;

use bsp::board;
use bsp::hal::flexpwm::{self, Channel, Pwm, SM};
use bsp::hal::iomuxc::{configure, Config, PullKeeper};
use bsp::ral;
use bsp::usbd::{BusAdapter, EndpointMemory, EndpointState, Speed};
use usb_device::bus::UsbBusAllocator;
use usb_device::device::{StringDescriptors, UsbDevice, UsbDeviceBuilder, UsbVidPid};
use usb_device::LangID;
use usbd_serial::SerialPort;

extern crate alloc;

#[global_allocator]
static HEAP: Heap = Heap::empty();
const HEAP_BYTES: usize = 32 * 1024;

static MILLIS: AtomicU32 = AtomicU32::new(0);

#[cortex_m_rt::exception]
fn SysTick() {
    MILLIS.fetch_add(1, Ordering::Relaxed);
}

/// The step drivers' pulse timing, busy-waited in core cycles at 600 MHz.
struct CycleDelay;

impl embedded_hal::delay::DelayNs for CycleDelay {
    fn delay_ns(&mut self, ns: u32) {
        cortex_m::asm::delay((u64::from(ns) * u64::from(board::ARM_FREQUENCY) / 1_000_000_000) as u32);
    }
}

/// PJRC's vendor id with the Teensy's serial product id, as Teensyduino's USB serial uses: the
/// panel's port chooser filters on it.
const VID_PID: UsbVidPid = UsbVidPid(0x16c0, 0x0483);

/// The USB serial port as embedded-io: every read and write polls the USB device first, so the
/// 1 kHz control loop services the bus.
struct UsbSerial {
    device: UsbDevice<'static, BusAdapter>,
    port: SerialPort<'static, BusAdapter>,
}

impl UsbSerial {
    fn poll(&mut self) {
        self.device.poll(&mut [&mut self.port]);
    }
}

impl embedded_io::ErrorType for UsbSerial {
    type Error = core::convert::Infallible;
}

impl embedded_io::ReadReady for UsbSerial {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        self.poll();
        // The CDC class has no peek; `read` answers 0 when nothing is there.
        Ok(true)
    }
}

impl embedded_io::Read for UsbSerial {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        Ok(self.port.read(buf).unwrap_or(0))
    }
}

impl embedded_io::Write for UsbSerial {
    /// Writes what the USB buffers take now (the firmware keeps the rest for the next tick);
    /// with no host listening nothing is taken, as a serial line drops what nobody reads.
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        self.poll();
        Ok(self.port.write(buf).unwrap_or(0))
    }

    fn flush(&mut self) -> Result<(), Self::Error> {
        let _ = self.port.flush();
        Ok(())
    }
}

/// The roll servo on FlexPWM2 submodule 2, output A (Teensy pin 6): a 20 ms period from the
/// 150 MHz IPG clock divided by 64, one count 0.427 µs.
struct Servo {
    pwm: Pwm,
}

const SERVO_SM: SM = SM::SM2;
const SERVO_PRESCALER: u32 = 64;
const SERVO_COUNTS_PER_US: f32 = (board::IPG_FREQUENCY / SERVO_PRESCALER) as f32 / 1e6;
const SERVO_PERIOD_COUNTS: u16 = (20_000.0 * SERVO_COUNTS_PER_US) as u16;

/// The submodule's count `counts` after its start at `i16::MIN` (a period fits in 16 bits).
const fn counts_from_start(counts: u16) -> i16 {
    (i16::MIN as i32 + counts as i32) as i16
}

impl Servo {
    fn new(mut pwm: Pwm) -> Servo {
        pwm.set_debug_enable(SERVO_SM, true);
        pwm.set_wait_enable(SERVO_SM, true);
        pwm.set_clock_select(SERVO_SM, flexpwm::ClockSelect::Ipg);
        pwm.set_prescaler(SERVO_SM, flexpwm::Prescaler::Prescaler64);
        pwm.set_pair_operation(SERVO_SM, flexpwm::PairOperation::Independent);
        pwm.set_load_mode(SERVO_SM, flexpwm::LoadMode::reload_full());
        pwm.set_load_frequency(SERVO_SM, 1);
        pwm.set_initial_count(SERVO_SM, i16::MIN);
        pwm.set_value(SERVO_SM, flexpwm::FULL_RELOAD_VALUE_REGISTER, counts_from_start(SERVO_PERIOD_COUNTS - 1));
        pwm.set_turn_on(SERVO_SM, Channel::A, i16::MIN);
        pwm.set_turn_off(SERVO_SM, Channel::A, i16::MIN);
        pwm.set_output_enable(SERVO_SM.mask(), Channel::A);
        pwm.set_load_ok(SERVO_SM.mask());
        pwm.set_run(SERVO_SM.mask());
        Servo { pwm }
    }
}

impl embedded_hal::pwm::ErrorType for Servo {
    type Error = core::convert::Infallible;
}

impl embedded_hal::pwm::SetDutyCycle for Servo {
    fn max_duty_cycle(&self) -> u16 {
        SERVO_PERIOD_COUNTS
    }

    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), Self::Error> {
        self.pwm.set_turn_off(SERVO_SM, Channel::A, counts_from_start(duty.min(SERVO_PERIOD_COUNTS)));
        self.pwm.set_load_ok(SERVO_SM.mask());
        Ok(())
    }
}

/// The pressure sensor on LPI2C1 (pins 19 SCL, 18 SDA) and the IMU on LPI2C3 (pins 16 SCL,
/// 17 SDA): a bus each, so neither waits on the other's transfers. No battery monitor yet.
struct TeensySensors {
    pressure: Ms5837<Lpi2c>,
    imu: Bno055<Lpi2c>,
}

impl Sensors for TeensySensors {
    fn read(&mut self, now_ms: u32) -> Readings {
        self.pressure.poll(now_ms);
        self.imu.poll(now_ms);
        Readings {
            pressure_pa: self.pressure.pressure_pa(now_ms),
            attitude: self.imu.attitude(now_ms),
            battery_v: f32::NAN,
        }
    }
}

/// The parameter store: the first 4 KB sector of the Teensy 4.1's EEPROM-emulation area of its
/// flash (offset 0x7C_0000 of the 8 MB; PJRC reserves the top 256 KB for it and the restore
/// program), erased and programmed through the i.MX RT1062's ROM FlexSPI NOR driver (NXP's
/// `fsl_romapi`), read back through the memory-mapped flash at boot. The code runs from ITCM
/// (imxrt-rt's layout), so nothing executes from the flash while it is written. **Not yet run on
/// a Teensy here**: a save the ROM refuses answers "rejected", and the image's CRC keeps a bad
/// read from loading.
struct FlashStore {
    /// The boot ROM's FlexSPI NOR configuration, the FCB at the flash's start, copied to RAM with
    /// its flash size set to the Teensy 4.1's 8 MB (teensy4-fcb's says 2 MB, the Teensy 4.0's).
    config: FlexspiNorConfig,
}

/// NXP's `flexspi_nor_config_t`: 512 bytes.
#[repr(C, align(4))]
struct FlexspiNorConfig([u32; 128]);

/// NXP's `flexspi_nor_driver_interface_t`, as far as used.
#[repr(C)]
struct FlexspiNorDriver {
    version: u32,
    init: unsafe extern "C" fn(u32, *mut FlexspiNorConfig) -> i32,
    program: unsafe extern "C" fn(u32, *mut FlexspiNorConfig, u32, *const u32) -> i32,
    erase_all: unsafe extern "C" fn(u32, *mut FlexspiNorConfig) -> i32,
    erase: unsafe extern "C" fn(u32, *mut FlexspiNorConfig, u32, u32) -> i32,
    read: unsafe extern "C" fn(u32, *mut FlexspiNorConfig, *mut u32, u32, u32) -> i32,
    clear_cache: unsafe extern "C" fn(u32),
}

/// NXP's `bootloader_api_entry_t`, as far as used.
#[repr(C)]
struct RomApiTree {
    version: u32,
    copyright: *const u8,
    run_bootloader: *const (),
    reserved0: *const u32,
    flexspi_nor_driver: *const FlexspiNorDriver,
}

/// Where the ROM keeps its API tree's address (i.MX RT1060 reference manual, "ROM APIs").
const ROM_API_TREE: usize = 0x0020_001C;
const FLEXSPI_INSTANCE: u32 = 0;
const FLASH_BASE: usize = 0x6000_0000;
const FLASH_BYTES: u32 = 8 * 1024 * 1024;
/// `sflashA1Size` in the configuration: word 20 (byte 0x50).
const A1_SIZE_WORD: usize = 20;
const STORE_OFFSET: u32 = 0x7C_0000;
const SECTOR_BYTES: u32 = 4096;
const PAGE_BYTES: usize = 256;

impl FlashStore {
    fn new() -> FlashStore {
        // SAFETY: the FCB is the first 512 bytes of the memory-mapped flash, always readable.
        let mut config = unsafe { core::ptr::read_volatile(FLASH_BASE as *const FlexspiNorConfig) };
        config.0[A1_SIZE_WORD] = FLASH_BYTES;
        FlashStore { config }
    }

    fn driver() -> &'static FlexspiNorDriver {
        // SAFETY: the ROM's API tree lies at a fixed address on every i.MX RT1060 and lives forever.
        unsafe { &*(**(ROM_API_TREE as *const *const RomApiTree)).flexspi_nor_driver }
    }
}

impl ParamStore for FlashStore {
    fn load(&mut self) -> Option<Vec<u8>> {
        let base = (FLASH_BASE + STORE_OFFSET as usize) as *const u8;
        // SAFETY: the store's sector is inside the memory-mapped flash; reads have no effect.
        let byte = |i: usize| unsafe { core::ptr::read_volatile(base.add(i)) };
        // The image says its own length (magic, version, count, values, CRC); erased flash is 0xFF.
        let count = u16::from_le_bytes([byte(5), byte(6)]) as usize;
        let len = 7 + 4 * count + 4;
        let magic = [byte(0), byte(1), byte(2), byte(3)] == glidewright_firmware::SAVED_MAGIC;
        (magic && len <= PAGE_BYTES * 4).then(|| (0..len).map(byte).collect())
    }

    fn save(&mut self, image: &[u8]) -> bool {
        if image.len() > PAGE_BYTES * 4 {
            return false;
        }
        let driver = FlashStore::driver();
        let config = &mut self.config as *mut FlexspiNorConfig;
        // SAFETY: the ROM driver's documented calls, on a sector the firmware owns; the code and
        // data run from ITCM, DTCM and OCRAM, so the flash being written is not executed.
        unsafe {
            if (driver.init)(FLEXSPI_INSTANCE, config) != 0
                || (driver.erase)(FLEXSPI_INSTANCE, config, STORE_OFFSET, SECTOR_BYTES) != 0
            {
                return false;
            }
            for (i, chunk) in image.chunks(PAGE_BYTES).enumerate() {
                let mut page = [0xFFFF_FFFFu32; PAGE_BYTES / 4];
                for (j, byte) in chunk.iter().enumerate() {
                    let shift = 8 * (j % 4);
                    page[j / 4] = (page[j / 4] & !(0xFF << shift)) | (u32::from(*byte) << shift);
                }
                let address = STORE_OFFSET + (i * PAGE_BYTES) as u32;
                if (driver.program)(FLEXSPI_INSTANCE, config, address, page.as_ptr()) != 0 {
                    return false;
                }
            }
            (driver.clear_cache)(FLEXSPI_INSTANCE);
        }
        true
    }
}

/// The i.MX RT's WDOG1: a 1 s timeout, serviced by writing 0x5555 then 0xAAAA.
struct Watchdog(ral::wdog::WDOG1);

impl Watchdog {
    fn start(wdog: ral::wdog::WDOG1) -> Watchdog {
        // WT = 1: a 1.0 s time-out (0.5 s a count, from 0.5 s); WDE: enable. The time-out resets
        // the chip (WDOG1's reset output); WDT only adds the WDOG_B pin, left as it is.
        ral::modify_reg!(ral::wdog, wdog, WCR, WT: 1, WDE: 1);
        Watchdog(wdog)
    }

    fn feed(&mut self) {
        ral::write_reg!(ral::wdog, self.0, WSR, 0x5555);
        ral::write_reg!(ral::wdog, self.0, WSR, 0xAAAA);
    }
}

/// What this board has of the paper's glider today.
const TEENSY41: Hardware = PAPER_GLIDER;

#[bsp::rt::entry]
fn main() -> ! {
    {
        static mut HEAP_MEM: [MaybeUninit<u8>; HEAP_BYTES] = [MaybeUninit::uninit(); HEAP_BYTES];
        // SAFETY: runs once, before any allocation; HEAP_MEM is used by nothing else.
        unsafe { HEAP.init(core::ptr::addr_of_mut!(HEAP_MEM) as usize, HEAP_BYTES) }
    }
    let board::Resources { mut pins, mut gpio2, mut gpio4, usb, flexpwm2, lpi2c1, lpi2c3, .. } =
        board::t41(board::instances());
    let mut core = cortex_m::Peripherals::take().expect("taken once, here");
    core.SYST.set_clock_source(SystClkSource::Core);
    core.SYST.set_reload(board::ARM_FREQUENCY / 1000 - 1);
    core.SYST.clear_current();
    core.SYST.enable_interrupt();
    core.SYST.enable_counter();

    // The home switches close to ground: pulled up, they read low when pressed.
    let pull_up = Config::zero().set_pull_keeper(Some(PullKeeper::Pullup22k));
    configure(&mut pins.p4, pull_up);
    configure(&mut pins.p8, pull_up);
    let on_port = "the pin is on this GPIO port";
    let shifter = StepDir::new(
        gpio4.output(pins.p2).expect(on_port),
        gpio4.output(pins.p3).expect(on_port),
        gpio4.input(pins.p4).expect(on_port),
        CycleDelay,
    );
    let pump = StepDir::new(
        gpio4.output(pins.p5).expect(on_port),
        gpio2.output(pins.p7).expect(on_port),
        gpio2.input(pins.p8).expect(on_port),
        CycleDelay,
    );
    let mut servo_pin = pins.p6;
    bsp::hal::iomuxc::flexpwm::prepare(&mut servo_pin);
    let servo = Servo::new(flexpwm2);
    let led = board::led(&mut gpio2, pins.p13);
    let pressure_bus = board::lpi2c(lpi2c1, pins.p19, pins.p18, board::Lpi2cClockSpeed::KHz400);
    let imu_bus = board::lpi2c(lpi2c3, pins.p16, pins.p17, board::Lpi2cClockSpeed::KHz400);

    let endpoint_memory = cortex_m::singleton!(: EndpointMemory<2048> = EndpointMemory::new()).unwrap();
    let endpoint_state = cortex_m::singleton!(: EndpointState = EndpointState::max_endpoints()).unwrap();
    let bus = BusAdapter::with_speed(usb, endpoint_memory, endpoint_state, Speed::LowFull);
    let bus = cortex_m::singleton!(: UsbBusAllocator<BusAdapter> = UsbBusAllocator::new(bus)).unwrap();
    let port = SerialPort::new(bus);
    let device = UsbDeviceBuilder::new(bus, VID_PID)
        .strings(&[StringDescriptors::new(LangID::EN_US).manufacturer("Glidewright").product("Glidewright glider")])
        .expect("one language's strings")
        .device_class(usbd_serial::USB_CLASS_CDC)
        .build();

    let mut firmware = Firmware::boot(
        concat!(env!("CARGO_PKG_VERSION"), "-teensy41"),
        TEENSY41,
        UsbSerial { device, port },
        shifter,
        pump,
        servo,
        TeensySensors { pressure: Ms5837::new(pressure_bus), imu: Bno055::new(imu_bus) },
        FlashStore::new(),
    );
    // SAFETY: the watchdog's register block is taken once, here, and used by nothing else.
    let mut watchdog = Watchdog::start(unsafe { ral::wdog::WDOG1::instance() });
    let mut last_ms = MILLIS.load(Ordering::Relaxed);
    loop {
        let now = MILLIS.load(Ordering::Relaxed);
        if now == last_ms {
            cortex_m::asm::wfi();
            continue;
        }
        firmware.tick(now);
        watchdog.feed();
        // A heartbeat a second.
        if (now / 500).is_multiple_of(2) {
            led.set();
        } else {
            led.clear();
        }
        last_ms = now;
    }
}
