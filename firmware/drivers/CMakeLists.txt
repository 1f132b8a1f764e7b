# IMU chip drivers, written against hal::ImuBus and hal::Clock.
