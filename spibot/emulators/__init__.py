"""Emulated devices that speak the real wire and register protocols (bring-up tests, SITL).

Each emulator takes its device state from plain callables or objects (a joint angle, a line
tension, a distance, an acceleration), never from MuJoCo, so the same classes can be served by
a test, by `spibot hw` against a bench state, or later by a SITL world process:

- `hiwonder`: the HX-35H servo bus (half-duplex serial), `dynamixel`: the MX-64AR winch
  (Protocol 2.0); both are byte devices served on a pty (`serial_link.PtyServer`, whose slave
  path the real drivers open through pyserial / dynamixel-sdk) or in memory
  (`serial_link.InMemorySerial`, a pyserial-like object);
- `i2c`: an smbus2.SMBus-like bus with the ADS1115 and MPU6050 register maps;
- `gpio`: a `GpioBackend` whose HC-SR04 pins answer Trig with an Echo pulse of the right width,
  polled by the driver (the Jetson.GPIO case) or timed from stamped edges (`time_echo`, the
  libgpiod case: exact under any CPU load);
- `bench`: a static bench state and the factories `spibot.hardware.robot_devices` uses when
  the hardware config selects the `emulated` backends.
"""
