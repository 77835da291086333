/* SPDX-License-Identifier: MIT */
/* stm32f405.h - the STM32F405 registers the rig firmware uses, from the reference
 * manual (RM0090), register by register.  No vendor header: only what board.c touches. */
#ifndef FLEXARM_STM32F405_H
#define FLEXARM_STM32F405_H

#include <stdint.h>

#define FA_REG(addr) (*(volatile uint32_t *)(uintptr_t)(addr))

/* ---- core (Cortex-M4) ---- */
#define SYST_CSR FA_REG(0xE000E010u)
#define SYST_RVR FA_REG(0xE000E014u)
#define SYST_CVR FA_REG(0xE000E018u)
#define SCB_ICSR FA_REG(0xE000ED04u)
#define SCB_ICSR_PENDSTSET (1u << 26)
#define SCB_ICSR_NMIPENDSET (1u << 31)
#define NVIC_ISER(n) FA_REG(0xE000E100u + 4u * (n))
#define NVIC_ISPR(n) FA_REG(0xE000E200u + 4u * (n))
#define NVIC_IPR8(irq) (*(volatile uint8_t *)(uintptr_t)(0xE000E400u + (irq)))

/* ---- RCC (RM0090 §7.3) ---- */
#define RCC_BASE 0x40023800u
#define RCC_CR FA_REG(RCC_BASE + 0x00u)
#define RCC_PLLCFGR FA_REG(RCC_BASE + 0x04u)
#define RCC_CFGR FA_REG(RCC_BASE + 0x08u)
#define RCC_CIR FA_REG(RCC_BASE + 0x0Cu)
#define RCC_AHB1ENR FA_REG(RCC_BASE + 0x30u)
#define RCC_APB1ENR FA_REG(RCC_BASE + 0x40u)
#define RCC_APB2ENR FA_REG(RCC_BASE + 0x44u)
#define RCC_CSR FA_REG(RCC_BASE + 0x74u)
#define RCC_CR_HSION (1u << 0)
#define RCC_CR_HSIRDY (1u << 1)
#define RCC_CR_HSEON (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_CSSON (1u << 19)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)
#define RCC_PLLCFGR_SRC_HSE (1u << 22)
#define RCC_CFGR_SW_PLL 0x2u
#define RCC_CFGR_SWS_MASK (0x3u << 2)
#define RCC_CFGR_SWS_PLL (0x2u << 2)
#define RCC_CFGR_PPRE1_DIV4 (0x5u << 10)
#define RCC_CFGR_PPRE2_DIV2 (0x4u << 13)
#define RCC_CFGR_PPRE1_MASK (0x7u << 10)
#define RCC_CFGR_PPRE2_MASK (0x7u << 13)
#define RCC_CIR_CSSF (1u << 7)          /* clock security system: the HSE failed */
#define RCC_CIR_CSSC (1u << 23)         /* write 1: clear CSSF */
#define RCC_AHB1ENR_GPIOA (1u << 0)
#define RCC_AHB1ENR_GPIOB (1u << 1)
#define RCC_AHB1ENR_GPIOC (1u << 2)
#define RCC_APB1ENR_TIM3 (1u << 1)
#define RCC_APB1ENR_TIM4 (1u << 2)
#define RCC_APB1ENR_TIM5 (1u << 3)
#define RCC_APB1ENR_USART2 (1u << 17)
#define RCC_APB1ENR_PWR (1u << 28)
#define RCC_APB1ENR_DAC (1u << 29)
#define RCC_APB2ENR_ADC1 (1u << 8)
#define RCC_CSR_IWDGRSTF (1u << 29)
#define RCC_CSR_RMVF (1u << 24)

/* ---- PWR and flash interface ---- */
#define PWR_CR FA_REG(0x40007000u)
#define PWR_CR_VOS (1u << 14)
#define FLASH_ACR FA_REG(0x40023C00u)
#define FLASH_ACR_LATENCY_5WS 5u
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN (1u << 9)
#define FLASH_ACR_DCEN (1u << 10)

/* ---- GPIO (RM0090 §8.4) ---- */
#define GPIOA_BASE 0x40020000u
#define GPIOB_BASE 0x40020400u
#define GPIOC_BASE 0x40020800u
#define GPIO_MODER(b) FA_REG((b) + 0x00u)
#define GPIO_OSPEEDR(b) FA_REG((b) + 0x08u)
#define GPIO_PUPDR(b) FA_REG((b) + 0x0Cu)
#define GPIO_IDR(b) FA_REG((b) + 0x10u)
#define GPIO_BSRR(b) FA_REG((b) + 0x18u)
#define GPIO_AFRL(b) FA_REG((b) + 0x20u)
#define GPIO_AFRH(b) FA_REG((b) + 0x24u)
#define GPIO_MODE_IN 0u
#define GPIO_MODE_OUT 1u
#define GPIO_MODE_AF 2u
#define GPIO_MODE_ANALOG 3u

/* ---- USART (RM0090 §30.6) ---- */
#define USART2_BASE 0x40004400u
#define USART_SR(b) FA_REG((b) + 0x00u)
#define USART_DR(b) FA_REG((b) + 0x04u)
#define USART_BRR(b) FA_REG((b) + 0x08u)
#define USART_CR1(b) FA_REG((b) + 0x0Cu)
#define USART_CR2(b) FA_REG((b) + 0x10u)
#define USART_CR3(b) FA_REG((b) + 0x14u)
#define USART_SR_ORE (1u << 3)
#define USART_SR_RXNE (1u << 5)
#define USART_SR_TXE (1u << 7)
#define USART_CR1_RE (1u << 2)
#define USART_CR1_TE (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_TXEIE (1u << 7)
#define USART_CR1_UE (1u << 13)
#define USART2_IRQn 38

/* ---- general-purpose timers TIM2..TIM5 (RM0090 §18.4) ---- */
#define TIM3_BASE 0x40000400u
#define TIM4_BASE 0x40000800u
#define TIM5_BASE 0x40000C00u
#define TIM_CR1(b) FA_REG((b) + 0x00u)
#define TIM_SMCR(b) FA_REG((b) + 0x08u)
#define TIM_DIER(b) FA_REG((b) + 0x0Cu)
#define TIM_SR(b) FA_REG((b) + 0x10u)
#define TIM_EGR(b) FA_REG((b) + 0x14u)
#define TIM_CCMR1(b) FA_REG((b) + 0x18u)
#define TIM_CCER(b) FA_REG((b) + 0x20u)
#define TIM_CNT(b) FA_REG((b) + 0x24u)
#define TIM_PSC(b) FA_REG((b) + 0x28u)
#define TIM_ARR(b) FA_REG((b) + 0x2Cu)
#define TIM_CR1_CEN (1u << 0)
#define TIM_CR1_URS (1u << 2)
#define TIM_DIER_UIE (1u << 0)
#define TIM_SR_UIF (1u << 0)
#define TIM_EGR_UG (1u << 0)
#define TIM_SMCR_SMS_ENC3 0x3u          /* encoder mode 3: count on both TI1 and TI2 edges */
#define TIM_CCMR1_CC1S_TI1 (1u << 0)
#define TIM_CCMR1_CC2S_TI2 (1u << 8)
#define TIM_CCMR1_IC1F_8 (0x3u << 4)    /* input filter: fCK_INT, N = 8 */
#define TIM_CCMR1_IC2F_8 (0x3u << 12)
#define TIM3_IRQn 29

/* ---- ADC1 (RM0090 §13.13) ---- */
#define ADC1_BASE 0x40012000u
#define ADC_SR(b) FA_REG((b) + 0x00u)
#define ADC_CR1(b) FA_REG((b) + 0x04u)
#define ADC_CR2(b) FA_REG((b) + 0x08u)
#define ADC_SMPR1(b) FA_REG((b) + 0x0Cu)
#define ADC_SMPR2(b) FA_REG((b) + 0x10u)
#define ADC_SQR1(b) FA_REG((b) + 0x2Cu)
#define ADC_SQR3(b) FA_REG((b) + 0x34u)
#define ADC_DR(b) FA_REG((b) + 0x4Cu)
#define ADC_CCR FA_REG(0x40012304u)
#define ADC_SR_EOC (1u << 1)
#define ADC_CR2_ADON (1u << 0)
#define ADC_CR2_EOCS (1u << 10)
#define ADC_CR2_SWSTART (1u << 30)
#define ADC_CCR_ADCPRE_DIV4 (0x1u << 16)

/* ---- DAC (RM0090 §14.5) ---- */
#define DAC_CR FA_REG(0x40007400u)
#define DAC_DHR12R1 FA_REG(0x40007408u)
#define DAC_CR_EN1 (1u << 0)

/* ---- independent watchdog (RM0090 §19.4) ---- */
#define IWDG_KR FA_REG(0x40003000u)
#define IWDG_PR FA_REG(0x40003004u)
#define IWDG_RLR FA_REG(0x40003008u)
#define IWDG_KEY_RELOAD 0xAAAAu
#define IWDG_KEY_UNLOCK 0x5555u
#define IWDG_KEY_START 0xCCCCu

#endif /* FLEXARM_STM32F405_H */
