//! RPC numbers and return codes (protocol/scanner.md).

pub const GRC_OK: u32 = 0;
pub const GRC_IVPARAM: u32 = 2;
pub const GRC_SYSBUSY: u32 = 13;
pub const TMC_ANGLE_OK: u32 = 1285;
pub const TMC_DIST_ERROR: u32 = 1292;
pub const TMC_BUSY: u32 = 1293;
pub const COM_CANT_DECODE_REQ: u32 = 3080;
pub const COM_PROC_UNAVAIL: u32 = 3081;
pub const COM_SRVR_RX_CHECKSUM_ERROR: u32 = 3101;

pub const COM_NULL_PROC: u32 = 0;
pub const COM_SET_DOUBLE_PRECISION: u32 = 107;
pub const COM_GET_DOUBLE_PRECISION: u32 = 108;
pub const COM_GET_SW_VERSION: u32 = 110;
pub const CSV_GET_INSTRUMENT_NO: u32 = 5003;
pub const CSV_GET_INSTRUMENT_NAME: u32 = 5004;
pub const CSV_GET_SW_VERSION: u32 = 5034;
pub const TMC_GET_ANGLE5: u32 = 2107;
pub const TMC_GET_ANGLE1: u32 = 2003;
pub const TMC_DO_MEASURE: u32 = 2008;
pub const TMC_GET_SIMPLE_MEA: u32 = 2108;
pub const TMC_GET_COORDINATE: u32 = 2082;
pub const TMC_GET_STATION: u32 = 2009;
pub const TMC_SET_STATION: u32 = 2010;
pub const BAP_MEAS_DISTANCE_ANGLE: u32 = 17017;
pub const AUT_MAKE_POSITIONING: u32 = 9027;

pub const FEN_GET_EXTENSION: u32 = 31000;
pub const FEN_SET_SCAN_SETUP: u32 = 31001;
pub const FEN_GET_SCAN_SETUP: u32 = 31002;
pub const FEN_START_SCAN: u32 = 31003;
pub const FEN_STOP_SCAN: u32 = 31004;
pub const FEN_GET_SCAN_STATUS: u32 = 31005;
pub const FEN_RESEND: u32 = 31006;
