//! The glider firmware on QEMU's `mps2-an500` (a Cortex-M7): the same `glidewright-firmware` the
//! Teensy runs, flying the bench plant (`glidewright_firmware::bench`) instead of steppers and a
//! hull, so the emulator tests exercise the firmware's own code from the pins up.
//!
//! Why a plant on the board rather than the lab's simulator over a second UART: the emulated
//! glider is then one process with one serial port, deterministic in what it does (only the
//! host's timing varies), and the firmware sees step pulses, home switches and a pressure
//! reading as it would on the glider; the lab's dynamics model is `std` and f64, and feeding
//! it over a UART would need a second bridge process in every test.
//!
//! What the board provides: UART0 (CMSDK APB UART at 0x4000_4000) as the glider's serial port,
//! put on a pty by `-serial pty`; SysTick at 1 kHz as the clock; the CMSDK watchdog at
//! 0x4000_8000, fed after every tick (a missed 100 ms period is logged from its NMI, a second
//! resets the board); the parameter
//! store as a file on the host (`glider-params.bin` in QEMU's working folder) through Arm
//! semihosting, so a save survives a reset and a restart of QEMU, as flash would. The loop's
//! busy time per tick is measured on SysTick's counter (the core clock, 25 MHz here) and logged
//! every 10 s on semihosting's stdout.
//!
//! Written here rather than taken: the CMSDK UART and watchdog drivers (a few registers each; no
//! maintained crate drives them) and the semihosting file store.
#![no_std]
#![no_main]

use core::cell::RefCell;
use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicU32, Ordering};

use alloc::vec::Vec;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::{entry, exception};
use cortex_m_semihosting::{hprintln, nr, syscall};
use embedded_alloc::LlffHeap as Heap;
use glidewright_firmware::bench::{BenchAxis, BenchPin, BenchSensors, BenchServo, Plant};
use glidewright_firmware::{Firmware, ParamStore, StepDir, FIRMWARE_VERSION, PAPER_GLIDER};

extern crate alloc;

#[global_allocator]
static HEAP: Heap = Heap::empty();
/// The heap: the protocol's frames and strings (a few kB in flight at most).
const HEAP_BYTES: usize = 32 * 1024;

/// The mps2-an500's core clock (QEMU models it at 25 MHz).
const CORE_HZ: u32 = 25_000_000;
static MILLIS: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    MILLIS.fetch_add(1, Ordering::Relaxed);
}

/// The watchdog's first expiry (QEMU wires its interrupt to the NMI): a tick ran 100 ms late.
/// Logged and returned from; the second expiry, if the loop is still stuck, resets the board.
#[exception]
// SAFETY: cortex-m-rt asks NMI handlers to be `unsafe fn` because an NMI can preempt any
// critical section; this one only prints through semihosting and shares no state.
unsafe fn NonMaskableInt() {
    hprintln!("watchdog: the loop missed its 100 ms; a second miss resets the board");
}

/// The step pulses' waits, busy-waited in core cycles (the bench plant needs none, but the
/// loop's cycle figures then include what the real drivers' timing costs).
struct CycleDelay;

impl embedded_hal::delay::DelayNs for CycleDelay {
    fn delay_ns(&mut self, ns: u32) {
        cortex_m::asm::delay((u64::from(ns) * u64::from(CORE_HZ) / 1_000_000_000) as u32);
    }
}

/// The CMSDK APB UART (ARM DDI 0479): data, state, control, interrupt status, baud divider.
struct CmsdkUart {
    base: usize,
}

const UART_DATA: usize = 0x000;
const UART_STATE: usize = 0x004;
const UART_CTRL: usize = 0x008;
const UART_BAUDDIV: usize = 0x010;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;

impl CmsdkUart {
    /// UART0 of the mps2 boards, enabled for both directions at 115200 baud of a 25 MHz clock.
    fn uart0() -> CmsdkUart {
        let uart = CmsdkUart { base: 0x4000_4000 };
        uart.write_reg(UART_BAUDDIV, CORE_HZ / 115_200);
        uart.write_reg(UART_CTRL, 0b11);
        uart
    }

    fn read_reg(&self, offset: usize) -> u32 {
        // SAFETY: `base + offset` is a register of the UART in the board's memory map, aligned
        // and always mapped; a volatile read has no other effect than the device's.
        unsafe { core::ptr::read_volatile((self.base + offset) as *const u32) }
    }

    fn write_reg(&self, offset: usize, value: u32) {
        // SAFETY: as in `read_reg`; only this driver writes these registers.
        unsafe { core::ptr::write_volatile((self.base + offset) as *mut u32, value) }
    }
}

impl embedded_io::ErrorType for CmsdkUart {
    type Error = core::convert::Infallible;
}

impl embedded_io::ReadReady for CmsdkUart {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(self.read_reg(UART_STATE) & STATE_RX_FULL != 0)
    }
}

impl embedded_io::Read for CmsdkUart {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        let mut n = 0;
        while n < buf.len() && self.read_reg(UART_STATE) & STATE_RX_FULL != 0 {
            buf[n] = self.read_reg(UART_DATA) as u8;
            n += 1;
        }
        Ok(n)
    }
}

impl embedded_io::Write for CmsdkUart {
    /// Writes what the transmitter takes now (it holds one byte), never waiting: the firmware
    /// keeps the rest for the next tick.
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        let mut n = 0;
        while n < buf.len() && self.read_reg(UART_STATE) & STATE_TX_FULL == 0 {
            self.write_reg(UART_DATA, u32::from(buf[n]));
            n += 1;
        }
        Ok(n)
    }

    fn flush(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// The CMSDK APB watchdog (ARM DDI 0479): counts down from LOAD; the first time it reaches zero
/// it raises its interrupt and reloads, the second time (interrupt not cleared) it resets.
struct Watchdog;

const WDOG_BASE: usize = 0x4000_8000;
const WDOG_LOAD: usize = 0x000;
const WDOG_CTRL: usize = 0x008;
const WDOG_INTCLR: usize = 0x00C;
const WDOG_LOCK: usize = 0xC00;
const WDOG_UNLOCK_KEY: u32 = 0x1ACC_E551;

impl Watchdog {
    /// Starts it: a period of `ms`, reset enabled.
    fn start(ms: u32) -> Watchdog {
        Watchdog::write(WDOG_LOCK, WDOG_UNLOCK_KEY);
        Watchdog::write(WDOG_LOAD, CORE_HZ / 1000 * ms);
        Watchdog::write(WDOG_CTRL, 0b11); // INTEN | RESEN
        Watchdog::write(WDOG_LOCK, 0);
        Watchdog
    }

    /// Clears its interrupt, which reloads the counter.
    fn feed(&mut self) {
        Watchdog::write(WDOG_LOCK, WDOG_UNLOCK_KEY);
        Watchdog::write(WDOG_INTCLR, 1);
        Watchdog::write(WDOG_LOCK, 0);
    }

    fn write(offset: usize, value: u32) {
        // SAFETY: a register of the watchdog in the board's memory map, aligned and mapped.
        unsafe { core::ptr::write_volatile((WDOG_BASE + offset) as *mut u32, value) }
    }
}

/// The parameter store: a file on the host, through Arm semihosting (QEMU's
/// `-semihosting-config enable=on,target=native`).
struct SemihostingStore;

/// NUL-terminated, as semihosting wants it; relative to QEMU's working folder.
const STORE_FILE: &[u8] = b"glider-params.bin\0";
/// The longest image read back; the protocol's is 75 bytes today.
const STORE_MAX: usize = 1024;

impl SemihostingStore {
    fn open(mode: usize) -> Option<usize> {
        // SAFETY: SYS_OPEN reads the NUL-terminated name and its length; both are valid.
        let fd = unsafe { syscall!(OPEN, STORE_FILE.as_ptr(), mode, STORE_FILE.len() - 1) };
        (fd as isize >= 0).then_some(fd)
    }

    fn close(fd: usize) {
        // SAFETY: `fd` came from a successful SYS_OPEN.
        unsafe { syscall!(CLOSE, fd) };
    }
}

impl ParamStore for SemihostingStore {
    fn load(&mut self) -> Option<Vec<u8>> {
        let fd = SemihostingStore::open(nr::open::R_BINARY)?;
        // SAFETY: `fd` is open.
        let len = unsafe { syscall!(FLEN, fd) } as isize;
        let image = (0..=STORE_MAX as isize).contains(&len).then(|| {
            let mut buf = alloc::vec![0u8; len as usize];
            // SAFETY: `buf` holds `len` writable bytes; SYS_READ returns how many it did not read.
            let unread = unsafe { syscall!(READ, fd, buf.as_mut_ptr(), buf.len()) };
            buf.truncate(buf.len() - unread.min(buf.len()));
            buf
        });
        SemihostingStore::close(fd);
        image.filter(|image| !image.is_empty())
    }

    fn save(&mut self, image: &[u8]) -> bool {
        let Some(fd) = SemihostingStore::open(nr::open::W_TRUNC_BINARY) else { return false };
        // SAFETY: `image` is `len` readable bytes; SYS_WRITE returns how many it did not write.
        let unwritten = unsafe { syscall!(WRITE, fd, image.as_ptr(), image.len()) };
        SemihostingStore::close(fd);
        unwritten == 0
    }
}

/// SysTick's count down within the present millisecond, in core cycles.
fn cycles_into_ms() -> u32 {
    let reload = CORE_HZ / 1000 - 1;
    reload - SYST::get_current()
}

#[entry]
fn main() -> ! {
    {
        static mut HEAP_MEM: [MaybeUninit<u8>; HEAP_BYTES] = [MaybeUninit::uninit(); HEAP_BYTES];
        // SAFETY: runs once, before any allocation; HEAP_MEM is used by nothing else.
        unsafe { HEAP.init(core::ptr::addr_of_mut!(HEAP_MEM) as usize, HEAP_BYTES) }
    }
    let mut core = cortex_m::Peripherals::take().expect("taken once, here");
    core.SYST.set_clock_source(SystClkSource::Core);
    core.SYST.set_reload(CORE_HZ / 1000 - 1);
    core.SYST.clear_current();
    core.SYST.enable_interrupt();
    core.SYST.enable_counter();

    // Power-off left the shifter and the engine somewhere: the firmware homes them.
    let plant = RefCell::new(Plant::new(PAPER_GLIDER, 37.0, 55.0));
    let motor = |axis| {
        let (step, dir, home) = BenchPin::axis(&plant, axis);
        StepDir::new(step, dir, home, CycleDelay)
    };
    let mut firmware = Firmware::boot(
        concat!(env!("CARGO_PKG_VERSION"), "-qemu"),
        PAPER_GLIDER,
        CmsdkUart::uart0(),
        motor(BenchAxis::Shifter),
        motor(BenchAxis::Pump),
        BenchServo::new(&plant),
        BenchSensors::new(&plant),
        SemihostingStore,
    );
    hprintln!(
        "glidewright firmware {} (core {}) on qemu mps2-an500: booted, saved parameters: {:?}",
        concat!(env!("CARGO_PKG_VERSION"), "-qemu"),
        FIRMWARE_VERSION,
        firmware.boot_load()
    );
    let mut watchdog = Watchdog::start(100);
    let mut last_ms = MILLIS.load(Ordering::Relaxed);
    let mut worst_cycles = 0;
    let mut worst_period = 0;
    let mut last_started: Option<u32> = None;
    let mut next_report_ms = last_ms + 10_000;
    let mut state = firmware.telemetry().state;
    loop {
        let now = MILLIS.load(Ordering::Relaxed);
        if now == last_ms {
            cortex_m::asm::wfi();
            continue;
        }
        let started = cycles_into_ms();
        // From the start of the tick before to this one's: a millisecond unless a tick overran.
        if let Some(before) = last_started {
            let period = now.wrapping_sub(last_ms) * (CORE_HZ / 1000) + started - before;
            worst_period = worst_period.max(period);
        }
        last_started = Some(started);
        firmware.tick(now);
        plant.borrow_mut().advance(now.wrapping_sub(last_ms) as f32 / 1000.0);
        let ended = cycles_into_ms();
        // A tick that crossed a millisecond boundary wrapped the counter once.
        let busy =
            if MILLIS.load(Ordering::Relaxed) == now { ended - started } else { ended + CORE_HZ / 1000 - started };
        worst_cycles = worst_cycles.max(busy);
        if busy > CORE_HZ / 1000 {
            hprintln!("overrun: the tick at {} ms took {} cycles ({} us)", now, busy, busy / 25);
            last_started = None;
        }
        watchdog.feed();
        last_ms = now;
        let now_state = firmware.telemetry().state;
        if now_state != state {
            state = now_state;
            hprintln!("state: {:?} at {} ms (last abort: {:?})", state, now, firmware.dive().last_abort());
            // The print took time of its own: the next period is not the loop's.
            last_started = None;
        }
        if now.wrapping_sub(next_report_ms) as i32 >= 0 {
            hprintln!(
                "loop: worst tick {} cycles ({} us at 25 MHz), worst period {} cycles ({} us); state {:?}, {} ticks",
                worst_cycles,
                worst_cycles / 25,
                worst_period,
                worst_period / 25,
                firmware.telemetry().state,
                firmware.stats().ticks
            );
            next_report_ms = now + 10_000;
            last_started = None;
        }
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("firmware panic: {}", info);
    // The watchdog resets the board.
    loop {
        cortex_m::asm::nop();
    }
}
